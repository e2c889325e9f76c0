"""The laws on the matched model: a plant equal to the control model (no friction, no
spool dynamics, T = T_S, flow exactly the fitted polynomials), sampled finely. The
tracking error must follow e''' + K_a e'' + K_v e' + K_y e = 0 (Eq. 20) and the pressure
errors e' = -k e (Eq. 26), in closed form."""

import numpy as np
import pytest

from pneumadrive.control.base import Measurement, Reference
from pneumadrive.control.laws import PositionTracking, PressureRegulation
from pneumadrive.control.model import identify
from pneumadrive.control.position import PositionGains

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

    def run(self, controller, z0, reference, duration):
        z = np.array(z0, float)
        n = int(round(duration / TS))
        out = np.empty((n + 1, 4))
        for k in range(n + 1):
            out[k] = z
            a = self.rates(z, 0.0, 0.0)[1]
            m = Measurement(z[0], z[1], a, z[2], z[3])
            if k == 0:
                controller.reset(m, reference)
            u_p, u_n = controller.step(k * TS, m, reference)
            k1 = self.rates(z, u_p, u_n)
            k2 = self.rates(z + TS / 2 * k1, u_p, u_n)
            k3 = self.rates(z + TS / 2 * k2, u_p, u_n)
            k4 = self.rates(z + TS * k3, u_p, u_n)
            z = z + TS / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return np.arange(n + 1) * TS, out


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
