"""The drive linearised: its operating point is a steady state of the compiled plant, the
Jacobian has the closed-form entries the model's equations give and agrees with plain
finite differences of the compiled right-hand side, and small steps of the nonlinear
drive follow the linear model's step response."""

import math

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.engine.linearize import _Plant
from pneumadrive.errors import ParameterError
from pneumadrive.plant.state import PN, PP, V, XN, XP, Y

ct = pytest.importorskip("control")
TS = 1e-3


def _rates(bench, op):
    plant = _Plant(bench, op.x[Y], op.x[V], op.x[PP], op.x[PN])
    return plant, plant.rates(op.x, op.mode, *op.u)


@pytest.mark.parametrize("velocity", [0.0, 0.05, -0.12])
def test_the_point_is_a_steady_state(velocity):
    bench = pn.default_bench()
    op = pn.Drive(bench).trim(velocity=velocity, position=-0.1)
    _, f = _rates(bench, op)
    scale = np.array([1.0, 1.0, 1e5, 1e5] + [1.0] * 9)
    np.testing.assert_allclose((f / scale)[1:10], 0.0, atol=1e-9)   # all but dy/dt = v
    assert f[Y] == pytest.approx(velocity, abs=1e-15)
    assert op.x[XP] == op.u[0] and op.x[XN] == op.u[1]


def test_the_jacobian_has_the_models_closed_form_entries():
    """Sliding at 50 mm/s, stick friction, polytropic chambers (Eq. 1, 2, 4)."""
    b = pn.default_bench()
    d = pn.Drive(b)
    op = d.trim(velocity=0.05, position=0.05, pressure_n="5 bar")
    sys = d.linearize(op)
    assert sys.state_labels == ["y", "v", "p_P", "p_N", "x_P", "dx_P", "ddx_P", "x_N",
                                "dx_N", "ddx_N"]
    assert sys.input_labels == ["u_P", "u_N"] and sys.output_labels == ["y", "v", "p_P", "p_N"]
    A, B = sys.A, sys.B
    i = {n: k for k, n in enumerate(sys.state_labels)}
    c, fr, m = b.cylinder, b.friction, b.load.mass
    assert A[i["y"], i["v"]] == pytest.approx(1.0, rel=1e-9)
    assert A[i["v"], i["p_P"]] == pytest.approx(c.area_p / m, rel=1e-6)
    assert A[i["v"], i["p_N"]] == pytest.approx(-c.area_n / m, rel=1e-6)
    stribeck = (fr.static_force_pos - fr.coulomb_force_pos) * fr.stribeck_constant * math.exp(
        -fr.stribeck_constant * 0.05)
    assert A[i["v"], i["v"]] == pytest.approx(-(b.load.viscous_friction - stribeck) / m,
                                              rel=1e-6)
    # dp_P/dt = k / V_P (R T q_P - p_P S_P v): its v-derivative, and no y-derivative at a
    # point where the bracket vanishes
    k = b.air.polytropic_index
    vol_p = c.dead_volume_p + c.area_p * (op.x[Y] + c.stroke / 2)
    assert A[i["p_P"], i["v"]] == pytest.approx(-k * op.x[PP] * c.area_p / vol_p, rel=1e-6)
    assert abs(A[i["p_P"], i["y"]]) < 1e-6 * abs(A[i["p_P"], i["v"]])
    a11, a12, a13 = b.valve.coefficients()
    for side, u in (("P", 0), ("N", 1)):
        row = i[f"ddx_{side}"]
        assert A[row, i[f"x_{side}"]] == pytest.approx(-a13, rel=1e-6)
        assert A[row, i[f"dx_{side}"]] == pytest.approx(-a12, rel=1e-6)
        assert A[row, i[f"ddx_{side}"]] == pytest.approx(-a11, rel=1e-6)
        assert B[row, u] == pytest.approx(a13, rel=1e-6)
    np.testing.assert_array_equal(np.delete(B, [i["ddx_P"], i["ddx_N"]], axis=0), 0.0)


@pytest.mark.parametrize("chamber", ["polytropic", "thermal"])
def test_the_jacobian_agrees_with_plain_finite_differences(chamber):
    """Against one-sided differences of the compiled rates at other steps (theta carried
    with the pressure in polytropic chambers, as the linearisation does)."""
    b = pn.default_bench()
    if chamber == "thermal":
        b = b.replace(**{"chamber.heat_transfer": "50 W/(m^2 K)"})
    sys = pn.Drive(b).linearize(velocity=-0.08, position=0.1)
    op = pn.Drive(b).trim(velocity=-0.08, position=0.1)
    if chamber == "thermal":
        assert "theta_P" in sys.state_labels
    plant, f0 = _rates(b, op)
    from pneumadrive.plant.state import STATE

    names = [s.name for s in STATE.slots]
    keep = [names.index(n) for n in sys.state_labels]
    steps = {"y": 1e-5, "v": 1e-5, "p_P": 20.0, "p_N": 20.0, "theta_P": 1e-6, "theta_N": 1e-6}
    for j, k in enumerate(keep):
        h = steps.get(names[k], 1e-5)
        x = op.x.copy()
        x[k] += h
        fd = (plant.rates(x, op.mode, *op.u) - f0)[keep] / h
        # each row against its own scale (a row's entries span many orders)
        row_scale = np.abs(sys.A).max(axis=1)
        bad = np.abs(sys.A[:, j] - fd) > 2e-3 * np.abs(fd) + 1e-4 * row_scale
        assert not bad.any(), (names[k], np.array(sys.state_labels)[bad], sys.A[bad, j], fd[bad])


@pytest.mark.parametrize("velocity,du", [(0.05, 0.02), (0.0, 0.01)])
def test_small_steps_of_the_nonlinear_drive_follow_the_linear_model(velocity, du):
    """The nonlinear drive (stepped, ideal sensors) from the point, with and without a
    push-pull step of du [V]; the difference of the two against the linear model's
    zero-order-hold step response, over 60 ms: within 3 % of its largest value. Stuck,
    the carriage does not move in either."""
    b = pn.default_bench()
    d = pn.Drive(b, sample_time=TS)
    op = d.trim(velocity=velocity, position=0.0)
    lin = ct.c2d(d.linearize(op), TS, method="zoh")
    n = 60

    def run(delta):
        drive = pn.Drive(b, sample_time=TS, initial=op.initial_state())
        out = [[drive.state[k] for k in ("y", "v", "p_P", "p_N")]]
        for _ in range(n):
            drive.step(op.u[0] + delta, op.u[1] - delta)
            out.append([drive.state[k] for k in ("y", "v", "p_P", "p_N")])
        return np.array(out)

    nonlinear = run(du) - run(0.0)
    resp = ct.forced_response(lin, T=np.arange(n + 1) * TS,
                              U=np.tile([[du], [-du]], (1, n + 1)))
    linear = resp.outputs.T
    for j, name in enumerate(("y", "v", "p_P", "p_N")):
        peak = np.abs(nonlinear[:, j]).max()
        if velocity == 0.0 and name in ("y", "v"):
            assert peak == 0.0 and np.abs(linear[:, j]).max() == 0.0
            continue
        assert peak > 0.0
        assert np.abs(nonlinear[:, j] - linear[:, j]).max() <= 0.03 * peak, name


def test_seal_friction_enters_the_force_rows_and_lugre_is_refused():
    """Seal friction growing by g [N/Pa] with each chamber's pressure (static and Coulomb
    alike): sliding towards +y, dv/dp_P = (S_P - g_P) / M and dv/dp_N = -(S_N + g_N) / M."""
    b = pn.default_bench()
    g_p, g_n = 2e-5, 1e-5
    seal = b.replace(**{"friction.model": "seal",
                        "friction.static_gain_pos_p": g_p, "friction.coulomb_gain_pos_p": g_p,
                        "friction.static_gain_pos_n": g_n, "friction.coulomb_gain_pos_n": g_n})
    sys = pn.Drive(seal).linearize(velocity=0.05)
    A, c, m = sys.A, seal.cylinder, seal.load.mass
    assert A[1, 2] == pytest.approx((c.area_p - g_p) / m, rel=1e-6)
    assert A[1, 3] == pytest.approx(-(c.area_n + g_n) / m, rel=1e-6)
    lugre = b.replace(**{"friction.model": "lugre"})
    with pytest.raises(ParameterError, match="lugre"):
        pn.Drive(lugre, substeps=4).linearize(velocity=0.05)


def test_bad_operating_points_are_one_line_errors():
    d = pn.Drive(pn.default_bench())
    with pytest.raises(ParameterError, match=r"position = 0.25 m: allowed range"):
        d.trim(position=0.25)
    with pytest.raises(ParameterError, match="not both"):
        d.trim(velocity=0.05, pressure_p="4 bar", pressure_n="4 bar")
    with pytest.raises(ParameterError, match="stiction band"):
        d.trim(pressure_p="6 bar", pressure_n="2 bar")
    with pytest.raises(ParameterError, match=r"pressure_p = 800000 Pa: allowed range"):
        d.trim(pressure_p="8 bar")
    with pytest.raises(ParameterError, match="OperatingPoint"):
        d.linearize("here")
    with pytest.raises(ParameterError, match="not both"):
        d.linearize(d.trim(), velocity=0.1)
