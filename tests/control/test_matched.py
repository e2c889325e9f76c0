"""The laws on the matched model: a plant equal to the control model (no friction, no
spool dynamics, T = T_S, flow exactly the fitted polynomials), sampled finely. The
tracking error must follow e''' + K_a e'' + K_v e' + K_y e = 0 (Eq. 20) and the pressure
errors e' = -k e (Eq. 26), in closed form."""

import numpy as np
import pytest

from pneumadrive.control.base import Measurement, Reference
from pneumadrive.control.laws import PositionGains, PositionTracking
from pneumadrive.control.supervisors import PressureRegulation
from pneumadrive.control.model import identify

TS = 1e-4


class MatchedPlant:
    """Eq. 8-10 of the paper with the identified phi, psi: the controller's own model."""

    def __init__(self, bench, model):
        c = bench.cylinder
        self.model, self.sp, self.sn = model, c.area_p, c.area_n
        self.half, self.vdp, self.vdn = c.stroke / 2, c.dead_volume_p, c.dead_volume_n
        self.m, self.b, self.fext = bench.load.mass, bench.load.viscous_friction, bench.external_force
        self.rt = bench.air.gas_constant * bench.supply.supply_temperature
        self.krt = bench.air.polytropic_index * self.rt

    def rates(self, z, u_p, u_n):
        y, v, p_p, p_n = z
        mdl = self.model
        v_p = self.vdp + self.sp * (self.half + y)
        v_n = self.vdn + self.sn * (self.half - y)
        q_p = mdl.leakage(p_p) + mdl.gain(p_p, np.sign(u_p)) * u_p
        q_n = mdl.leakage(p_n) + mdl.gain(p_n, np.sign(u_n)) * u_n
        return np.array([v, (self.sp * p_p - self.sn * p_n - self.b * v - self.fext) / self.m,
                         self.krt / v_p * (q_p - self.sp * p_p * v / self.rt),
                         self.krt / v_n * (q_n + self.sn * p_n * v / self.rt)])

    def run(self, controller, z0, reference, duration, ts=TS):
        z = np.array(z0, float)
        n = int(round(duration / ts))
        out = np.empty((n + 1, 4))
        for k in range(n + 1):
            out[k] = z
            a = self.rates(z, 0.0, 0.0)[1]
            m = Measurement(z[0], z[1], a, z[2], z[3])
            if k == 0:
                controller.reset(m, reference)
            u_p, u_n = controller.step(k * ts, m, reference)
            k1 = self.rates(z, u_p, u_n)
            k2 = self.rates(z + ts / 2 * k1, u_p, u_n)
            k3 = self.rates(z + ts / 2 * k2, u_p, u_n)
            k4 = self.rates(z + ts * k3, u_p, u_n)
            z = z + ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return np.arange(n + 1) * ts, out


@pytest.fixture(scope="module")
def matched(bench):
    model, _ = identify(bench)
    return MatchedPlant(bench, model), model


def _balanced(bench, p_p):
    return (p_p * bench.cylinder.area_p - bench.external_force) / bench.cylinder.area_n


@pytest.mark.parametrize("gains", [PositionGains(), PositionGains.from_poles([-20, -50, -60])])
def test_tracking_error_follows_the_closed_form_linear_dynamics(bench, matched, gains):
    plant, model = matched
    e0 = 1e-3
    z0 = [e0, 0.0, 4.5e5, _balanced(bench, 4.5e5)]
    t, z = plant.run(PositionTracking(bench, model, gains), z0, Reference(0.0, 0.0, 0.0, 0.0), 0.4)
    lam = gains.poles().real
    c = np.linalg.solve(np.vander(lam, 3, increasing=True).T, [e0, 0.0, 0.0])
    e_cf = np.exp(np.outer(t, lam)) @ c
    worst = np.max(np.abs(z[:, 0] - e_cf))
    print(f"poles {np.sort(lam)}: max |e - e_closed_form| = {worst:.2e} m (e0 = {e0:g} m)")
    assert worst < 0.01 * e0
    assert abs(z[-1, 0]) < 0.01 * e0


def test_tracking_a_moving_reference(bench, matched):
    """With a moving reference the error that starts at zero stays at zero (the law's
    feedforward j_d and the linearisation are exact on the matched model)."""
    from pneumadrive.trajectory import Move, Trajectory
    plant, model = matched
    traj = Trajectory(0.0, (Move(0.0, 0.5, 0.05),), 0.5, 0.5, 0.25)
    ctrl = PositionTracking(bench, model)
    z = np.array([0.0, 0.0, 4.5e5, _balanced(bench, 4.5e5)])
    worst = 0.0
    ctrl.reset(Measurement(*z[:2], 0.0, *z[2:]), Reference(0, 0, 0, 0))
    for k in range(5000):
        ref = Reference(*traj.evaluate(k * TS))
        a = plant.rates(z, 0, 0)[1]
        worst = max(worst, abs(z[0] - ref.y_d))
        u_p, u_n = ctrl.step(k * TS, Measurement(z[0], z[1], a, z[2], z[3]), ref)
        k1 = plant.rates(z, u_p, u_n)
        k2 = plant.rates(z + TS / 2 * k1, u_p, u_n)
        k3 = plant.rates(z + TS / 2 * k2, u_p, u_n)
        k4 = plant.rates(z + TS * k3, u_p, u_n)
        z = z + TS / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    print(f"max tracking error on a 50 mm move: {worst:.2e} m")
    assert worst < 5e-6


def test_pressure_errors_decay_as_exp_minus_k_t(bench, matched):
    plant, model = matched
    p0 = [4.5e5, _balanced(bench, 4.5e5)]
    target = (p0[0] + 3e3, p0[1] - 2e3)  # small enough that the valves do not saturate
    ctrl = PressureRegulation(bench, model, p_p_d=target[0], p_n_d=target[1], k_p=300.0, k_n=150.0)
    t, z = plant.run(ctrl, [0.0, 0.0] + p0, Reference(0.0, 0.0, 0.0, 0.0), 0.03)
    for col, k_x, p_d in ((2, 300.0, target[0]), (3, 150.0, target[1])):
        e = z[:, col] - p_d
        expected = e[0] * np.exp(-k_x * t)
        worst = np.max(np.abs(e - expected))
        # the zero-order hold makes e_(k+1) = (1 - k Ts) e_k: against exp(-k t) that is a
        # deviation of at most about (k Ts / 2) e^-1 |e0| (0.55 % at k Ts = 0.03)
        held = e[0] * (1.0 - k_x * TS) ** np.arange(t.size)
        worst_held = np.max(np.abs(e - held))
        print(f"k = {k_x:g} 1/s: max |e - e0 exp(-k t)| = {worst:.1f} Pa, against the held "
              f"decay {worst_held:.2f} Pa (e0 = {e[0]:g} Pa)")
        assert worst < (k_x * TS / 2 * np.exp(-1) + 1e-3) * abs(e[0])
        assert worst_held < 2e-3 * abs(e[0])


# --- the other position laws (control/others.py) ------------------------------------
from scipy.linalg import expm  # noqa: E402

from pneumadrive.control.laws import Backstepping, PIDFeedforward, SlidingMode, SuperTwisting  # noqa: E402


def _start(bench, e0=1e-3):
    return [e0, 0.0, 4.5e5, _balanced(bench, 4.5e5)]


def _surface(plant, z, lam):
    a = np.array([plant.rates(row, 0.0, 0.0)[1] for row in z])
    return a + 2 * lam * z[:, 1] + lam**2 * z[:, 0]


def test_backstepping_errors_follow_the_z_dynamics(bench, matched):
    plant, model = matched
    c1, c2, c3 = 30.0, 40.0, 80.0
    e0 = 1e-3
    t, z = plant.run(Backstepping(bench, model, c1=c1, c2=c2, c3=c3, sample_time=TS),
                     _start(bench, e0), Reference(0.0, 0.0, 0.0, 0.0), 0.4)
    a_mat = np.array([[-c1, 1.0, 0.0], [-1.0, -c2, 1.0], [0.0, -1.0, -c3]])
    z0 = np.array([e0, c1 * e0, e0 * (1 + c1 * c2)])
    e_cf = np.array([(expm(a_mat * tk) @ z0)[0] for tk in t[::100]])
    worst = np.max(np.abs(z[::100, 0] - e_cf))
    print(f"backstepping: max |e - closed form| = {worst:.2e} m")
    assert worst < 0.01 * e0
    # V = |z|^2 / 2 decays at least as exp(-2 min(c) t)
    v_cf = np.array([np.sum((expm(a_mat * tk) @ z0) ** 2) for tk in t[::100]])
    assert np.all(v_cf <= np.sum(z0**2) * np.exp(-2 * c1 * t[::100]) * 1.0001)


def test_sliding_mode_reaches_the_layer_then_decays_in_closed_form(bench, matched):
    plant, model = matched
    lam, k, phi, eta = 40.0, 20.0, 0.5, 60.0
    t, z = plant.run(SlidingMode(bench, model, lam=lam, k=k, phi=phi, eta=eta, sample_time=TS),
                     _start(bench), Reference(0.0, 0.0, 0.0, 0.0), 0.15)
    s = _surface(plant, z, lam)
    s0 = s[0]
    assert s0 > phi  # starts outside the boundary layer
    t1 = np.log((s0 + k / eta) / (phi + k / eta)) / eta  # reaching time
    s_cf = np.where(t < t1, (s0 + k / eta) * np.exp(-eta * t) - k / eta,
                    phi * np.exp(-(k / phi + eta) * (t - t1)))
    worst = np.max(np.abs(s - s_cf))
    print(f"sliding: reaches the layer at {t1 * 1e3:.1f} ms (bound |s0|/k = {s0 / k * 1e3:.0f} ms); "
          f"max |s - closed form| = {worst:.3e} m/s^2 (s0 = {s0:.2f})")
    assert t1 <= s0 / k
    assert worst < 0.02 * s0


def test_super_twisting_reaches_the_surface_in_finite_time(bench, matched):
    plant, model = matched
    lam = 50.0
    t, z = plant.run(SuperTwisting(bench, model, lam=lam, alpha=60.0, beta=20.0, sample_time=TS),
                     _start(bench), Reference(0.0, 0.0, 0.0, 0.0), 0.4)
    s = _surface(plant, z, lam)
    reached = np.flatnonzero(np.abs(s) > 1e-3 * abs(s[0]))[-1] + 1
    t_r = t[reached]
    print(f"super-twisting: |s| < 1e-3 |s0| from t = {t_r * 1e3:.1f} ms on")
    assert t_r < 0.2
    # then the error obeys (d/dt + lam)^2 e = 0
    e_r, de_r = z[reached, 0], z[reached, 1]
    tau = t[reached:] - t_r
    e_cf = (e_r + (de_r + lam * e_r) * tau) * np.exp(-lam * tau)
    assert np.max(np.abs(z[reached:, 0] - e_cf)) < 0.01 * 1e-3


@pytest.mark.slow
def test_pid_converges_on_the_matched_model(bench, matched):
    """PID is not model-based and promises no rate: it must be stable and converge (its
    integral supplies the leakage flow at rest, slowly: a time constant of seconds)."""
    plant, model = matched
    ts = 5e-4
    t, z = plant.run(PIDFeedforward(bench, model, sample_time=ts), _start(bench),
                     Reference(0.0, 0.0, 0.0, 0.0), 8.0, ts=ts)
    e = np.abs(z[:, 0])
    n = int(1.0 / ts)
    peaks = np.array([np.max(e[i:i + n]) for i in range(0, e.size - n, n)])
    print(f"pid: |e| envelope per second: {np.round(peaks * 1e3, 3)} mm")
    assert np.all(np.diff(peaks) < 0) and peaks[-1] < 0.1 * 1e-3
