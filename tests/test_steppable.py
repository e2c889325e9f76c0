"""The steppable Drive: a loop stepped from Python is simulate's, to the bit; snapshots
branch and rewind."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.control.base import Reference
from pneumadrive.experiments.scenario import build_controller

N = 4000  # 4 s: the first move and the stop


@pytest.fixture(scope="module")
def setup():
    scn = pn.load_scenario("paper-fig10")
    model, _ = pn.identify(scn.bench)
    return scn, model


def _stepped(scn, model, drive):
    ctrl = build_controller(scn, model)
    ref = scn.trajectory.evaluate(np.arange(N + 1) * 1e-3)
    m = drive.reset()
    for k in range(N):
        r = Reference(*ref[:, k])
        if k == 0:
            ctrl.reset(m, r)
        m = drive.step(*ctrl.step(k * 1e-3, m, r))
    return drive.result()


@pytest.mark.parametrize("samples", [N, None])  # the noise is the sample's, either way
def test_a_stepped_loop_is_simulate_to_the_bit(setup, samples):
    scn, model = setup
    drive = pn.Drive(scn.bench, sample_time=1e-3, substeps=scn.substeps, sensors=scn.sensors,
                     samples=samples)
    mine = _stepped(scn, model, drive)
    ref = pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                      duration=N * 1e-3, substeps=scn.substeps, sensors=scn.sensors)
    for name in ("y", "v", "p_P", "p_N", "F_f", "mode", "y_meas", "a_meas"):
        np.testing.assert_array_equal(mine[name], ref[name], err_msg=name)
    # the commands, but at the last sample (simulate records the one computed there)
    np.testing.assert_array_equal(mine["u_P"][:-1], ref["u_P"][:-1])
    assert [(e.t, e.kind) for e in mine.events] == [(e.t, e.kind) for e in ref.events]


def test_a_snapshot_rewinds_and_branches(setup):
    scn, _ = setup
    drive = pn.Drive(scn.bench, sensors=pn.SensorChain.ideal_sensors())
    drive.reset()
    for _ in range(200):
        drive.step(1.0, -1.0)
    snap = drive.get_state()
    first = [drive.step(2.0, -2.0) for _ in range(300)]
    events_first = len(drive.events)
    drive.set_state(snap)
    assert drive.k == 200 and len(drive.events) == snap.events
    again = [drive.step(2.0, -2.0) for _ in range(300)]
    assert again == first and len(drive.events) == events_first
    drive.set_state(snap)
    other = drive.step(-3.0, 3.0)
    assert other != first[0]
    assert drive.state["y"] == pytest.approx(drive.result()["y"][-1])


def test_an_unknown_length_grows_and_bad_commands_are_refused(setup):
    scn, _ = setup
    drive = pn.Drive(scn.bench, sensors=pn.SensorChain(seed=4))
    drive.reset()
    for _ in range(5000):  # past the first buffer of 4096 samples
        drive.step(0.5, -0.5)
    r = drive.result()
    assert r.t.size == 5001 and np.all(np.isfinite(r["y_meas"]))
    with pytest.raises(pn.ParameterError, match="commands must be finite"):
        drive.step(float("nan"), 0.0)
    with pytest.raises(pn.ParameterError, match="samples = 0"):
        pn.Drive(scn.bench, samples=0)


@pytest.mark.filterwarnings("ignore:Unused output")  # python-control: v, a, p_* unused
def test_the_drive_closes_a_python_control_interconnection(setup):
    """The README's example: the drive as a python-control nlsys, under a discrete
    P controller built in python-control; the same as stepping the Drive by hand."""
    ct = pytest.importorskip("control")
    scn, _ = setup
    K = 100.0  # V/m
    plant = pn.Drive(scn.bench, sample_time=1e-3, substeps=1).as_nlsys()
    ctrl = ct.nlsys(None, lambda t, x, u, p: [K * (u[0] - u[1]), -K * (u[0] - u[1])],
                    inputs=["r", "y"], outputs=["u_P", "u_N"], dt=1e-3, name="ctrl")
    loop = ct.interconnect(
        [plant, ctrl], connections=[["drive.u_P", "ctrl.u_P"], ["drive.u_N", "ctrl.u_N"],
                                    ["ctrl.y", "drive.y"]],
        inplist=["ctrl.r"], outlist=["drive.y"], inputs=["r"], outputs=["y"])
    T = np.arange(1000) * 1e-3
    resp = ct.input_output_response(loop, T, np.full(T.size, 0.01), X0=plant.x0)
    by_hand = pn.Drive(scn.bench, sample_time=1e-3, substeps=1)
    m, ys = by_hand.reset(), []
    for _ in T:
        ys.append(m.y)
        m = by_hand.step(K * (0.01 - m.y), -K * (0.01 - m.y))
    np.testing.assert_array_equal(resp.outputs, ys)
    assert resp.outputs[-1] > 0.005  # it went most of the way to the 10 mm reference


@pytest.mark.parametrize("label", ["valve P stuck", "load step 200 N", "position drift",
                                   "supply ramp to 3 bar in 2 s", "pressure n noise",
                                   "velocity stuck"])
def test_a_stepped_loop_with_a_fault_is_simulate_to_the_bit(setup, label):
    """The Drive takes a fault where the compiled loop does: the plant's before the
    sample is measured, the sensors' in the chain, a seized spool's in the commands."""
    scn, model = setup
    faults = (pn.fault_case(label, 1.5, end=3.0),)
    drive = pn.Drive(scn.bench, substeps=scn.substeps, sensors=scn.sensors, faults=faults)
    mine = _stepped(scn, model, drive)
    ref = pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                      duration=N * 1e-3, substeps=scn.substeps, sensors=scn.sensors,
                      faults=faults)
    free = pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                       duration=N * 1e-3, substeps=scn.substeps, sensors=scn.sensors)
    for name in ("y", "v", "p_P", "p_N", "x_P", "F_f", "mode", "y_meas", "v_meas",
                 "p_N_meas"):
        np.testing.assert_array_equal(mine[name], ref[name], err_msg=name)
    np.testing.assert_array_equal(mine["u_P"][:-1], ref["u_P"][:-1])
    assert [(e.t, e.kind) for e in mine.events] == [(e.t, e.kind) for e in ref.events]
    assert mine.info["faults"] == ref.info["faults"]
    assert any(not np.array_equal(mine[n], free[n]) for n in mine.names if n in free.names)


def test_a_snapshot_holds_what_the_faults_hold(setup):
    """Rewound to before a seizure, the spool seizes again where it is then; rewound into
    it, it stays seized; the state vector (as_nlsys) carries the faults as well."""
    scn, _ = setup
    drive = pn.Drive(scn.bench, sensors=pn.SensorChain.ideal_sensors(),
                     faults=(pn.fault_case("valve P stuck", 0.3),
                             pn.fault_case("load step 200 N", 0.25, end=0.4)))
    drive.reset()
    for _ in range(200):
        drive.step(1.0, -1.0)
    before = drive.get_state()
    first = [drive.step(2.0, -2.0) for _ in range(300)]
    x_p = drive.state["x_P"]
    inside = drive.get_state()
    later = [drive.step(-3.0, 3.0) for _ in range(100)]
    assert drive.state["x_P"] == x_p  # seized: the commands no longer move it
    drive.set_state(before)
    assert [drive.step(2.0, -2.0) for _ in range(300)] == first
    drive.set_state(inside)
    assert [drive.step(-3.0, 3.0) for _ in range(100)] == later
    drive.set_state(before)
    vec = drive.state_vector()
    again = [drive.step(2.0, -2.0) for _ in range(300)]
    drive.set_state_vector(vec)
    assert [drive.step(2.0, -2.0) for _ in range(300)] == again == first
    fresh = pn.Drive(scn.bench, sensors=pn.SensorChain.ideal_sensors())
    with pytest.raises(pn.ParameterError, match="set_state: a snapshot of another Drive"):
        fresh.set_state(before)
    with pytest.raises(pn.ParameterError, match=r"faults\[0\]: expected a Fault"):
        pn.Drive(scn.bench, faults=("valve P stuck",))
