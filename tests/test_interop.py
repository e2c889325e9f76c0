"""Results that convert: pandas, xarray, python-control, a short repr, time slices, plot."""

import numpy as np
import pytest

import pneumadrive as pn

pytestmark = pytest.mark.extras


@pytest.fixture(scope="module")
def run():
    from pneumadrive.experiments.scenario import build_controller
    scn = pn.load_scenario("paper-fig10")
    model, _ = pn.identify(scn.bench)
    return pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                       duration=4.0, sensors=scn.sensors)


def test_repr_is_one_short_line(run):
    text = repr(run)
    assert text.startswith("Result(4 s at Ts = 1 ms, 4001 samples; signals: y, v, a,")
    assert "\n" not in text and len(text) < 200


def test_a_time_slice_keeps_the_samples_and_events_inside(run):
    part = run[1.0:3.0]
    assert part.t[0] == pytest.approx(1.0) and part.t[-1] == pytest.approx(3.0)
    assert part.t.size == 2001
    np.testing.assert_array_equal(part["y"], run["y"][1000:3001])
    assert all(1.0 <= e.t <= 3.0 for e in part.events)
    assert len(part.events) == len([e for e in run.events if 1.0 <= e.t <= 3.0])
    assert run.between(None, 0.5).t.size == 501


def test_pandas_frame_has_the_units_in_its_columns(run):
    frame = run.to_pandas()
    assert frame.index.name == "t [s]" and frame.shape == (4001, len(run.names))
    np.testing.assert_array_equal(frame["p_P [Pa]"].to_numpy(), run["p_P"])
    assert frame.attrs["events"][0] == (run.events[0].t, run.events[0].kind)
    assert list(run.events_to_pandas().columns) == ["t [s]", "kind"]


def test_xarray_dataset_carries_units_and_events(run):
    ds = run.to_xarray()
    assert ds["y"].attrs["units"] == "m" and ds["t"].attrs["units"] == "s"
    np.testing.assert_array_equal(ds["u_P"].values, run["u_P"])
    assert ds.attrs["event_kinds"] == [e.kind for e in run.events]


def test_python_control_response_has_the_commands_as_inputs(run):
    resp = run.to_control()
    assert resp.input_labels == ["u_P", "u_N"]
    assert "y" in resp.output_labels and "u_P" not in resp.output_labels
    np.testing.assert_array_equal(resp.inputs[0], run["u_P"])
    np.testing.assert_array_equal(resp.outputs[resp.output_labels.index("y")], run["y"])
    np.testing.assert_array_equal(resp.time, run.t)


def test_plot_returns_a_figure_for_either_loop(run, bench):
    assert len(run.plot().axes) > 3
    open_loop = pn.simulate(bench, np.zeros((100, 2)))
    assert len(open_loop.plot(title="open").axes) == 5
