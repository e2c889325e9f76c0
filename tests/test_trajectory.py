"""C3 trajectories with static phases."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.trajectory import Move, Trajectory


def paper_like():
    return Trajectory(0.0, (Move(1, 2, 0.125), Move(12, 2, -0.125), Move(24, 2, 0.125)), 40.0,
                      0.5, 0.25)


def test_derivatives_are_consistent_and_continuous():
    traj = paper_like()
    t = np.linspace(0, 40, 400_001)
    y, v, a, j = traj.evaluate(t)
    dt = t[1] - t[0]
    for f, df in ((y, v), (v, a), (a, j)):
        np.testing.assert_allclose(np.gradient(f, dt)[1:-1], df[1:-1], atol=2e-4 * np.max(np.abs(df)))
        assert np.max(np.abs(np.diff(df))) < 1e-3 * np.max(np.abs(df))  # no jumps: C3
    assert y[-1] == 0.125 and np.max(np.abs(v)) == pytest.approx(35 / 16 * 0.25 / 2, rel=1e-6)
    # static phases are exactly static
    for t0, t1, y_s in traj.static_phases():
        inside = (t >= t0) & (t <= t1)
        assert np.all(v[inside] == 0) and np.all(a[inside] == 0) and np.all(y[inside] == y_s)
    assert [p[:2] for p in traj.static_phases()] == [(0, 1), (3, 12), (14, 24), (26, 40)]
    assert traj.total_displacement == pytest.approx(0.25)


@pytest.mark.parametrize("moves,match", [
    ((Move(1, 2, 0.3),), r"trajectory.moves\[0\].to = 0.3 m: outside the stroke \[-0.25, 0.25\] m"),
    ((Move(1, 0.5, 0.2),), r"peak speed 0.875 m/s exceeds trajectory.max_speed = 0.5 m/s"),
    ((Move(1, 2, 0.1), Move(2, 2, 0.0)), r"moves\[1\].start = 2 s: must be >= 3 s"),
    ((Move(39, 2, 0.1),), r"ends at 41 s, after trajectory.end = 40 s"),
])
def test_bad_trajectories_are_refused(moves, match):
    with pytest.raises(pn.ParameterError, match=match):
        Trajectory(0.0, moves, 40.0, 0.5, 0.25)


def test_from_dict_with_units_and_errors():
    data = {"start": "0 mm", "end": "10 s", "max_speed": "500 mm/s",
            "moves": [{"start": "1 s", "duration": "2 s", "to": "100 mm"}]}
    traj = Trajectory.from_dict(data, half_stroke=0.25)
    assert traj.moves[0].target == pytest.approx(0.1)
    with pytest.raises(pn.ParameterError, match="trajectory.speed: unknown key"):
        Trajectory.from_dict({**data, "speed": 1}, half_stroke=0.25)
    with pytest.raises(pn.ParameterError, match=r"moves\[0\]: expected exactly the keys"):
        Trajectory.from_dict({**data, "moves": [{"start": 1}]}, half_stroke=0.25)


def test_times_in_any_order_and_on_the_boundaries_give_each_time_its_value():
    """evaluate bisects sorted times; shuffled times, the moves' own boundaries and
    scalars give the value of each time alone (the polynomial of the move it is in)."""
    traj = paper_like()
    rng = np.random.default_rng(1)
    t = np.concatenate([rng.uniform(-1, 41, 500), [0, 1, 3, 12, 14, 24, 26, 40, 2.0]])
    rng.shuffle(t)
    table = traj.evaluate(t)
    alone = np.array([traj.evaluate(float(x)) for x in t]).T
    np.testing.assert_array_equal(table, alone)
    tau = (2.0 - 1) / 2
    assert table[0][t == 2.0][0] == 0.125 * tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3)
    assert table[0][t == 3.0][0] == 0.125 and table[1][t == 1.0][0] == 0.0
    assert traj.evaluate(np.zeros((2, 3))).shape == (4, 2, 3)


def test_many_moves_on_a_grid_give_each_time_its_value():
    """Thirty moves: each static stretch holds the last target until the next move
    (filled once, so evaluate stays linear in samples plus moves)."""
    moves = [Move(start=4.0 * k + 1.0, duration=2.0, target=0.1 * (-1) ** k) for k in range(30)]
    traj = Trajectory(0.0, moves, end=121.0, max_speed=0.5, half_stroke=0.125)
    t = np.arange(0, 121.0005, 0.01)
    table = traj.evaluate(t)
    pick = np.random.default_rng(2).integers(0, t.size, 400)
    alone = np.array([traj.evaluate(float(t[i])) for i in pick]).T
    np.testing.assert_array_equal(table[:, pick], alone)
    assert np.all(table[0][(t > 119.0)] == 0.1 * (-1) ** 29)


# --- sines and chirps --------------------------------------------------------------------

from hypothesis import given, settings, strategies as st  # noqa: E402


def _wave_trajectory(**wave):
    base = dict(start=1.0, duration=4.0, amplitude=0.01, frequency=2.0, ramp=0.5)
    base.update(wave)
    return pn.Trajectory(start_position=0.05, moves=(pn.Move(6.0, 1.0, 0.0),), end=8.0,
                         max_speed=0.5, half_stroke=0.25, waves=(pn.Wave(**base),))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(f0=st.floats(0.2, 5.0), f1=st.one_of(st.none(), st.floats(0.2, 5.0)),
       ramp=st.floats(0.1, 2.0))
def test_a_wave_is_c3_and_its_derivatives_are_its_own(f0, f1, ramp):
    """v, a, j are the derivatives of y, a, ... (against central differences), and all
    four are continuous at the wave's ends (zero there: C3 into the rest)."""
    try:
        traj = _wave_trajectory(frequency=f0, frequency_end=f1, ramp=ramp)
    except pn.ParameterError as exc:  # too fast for max_speed: refused, and said so
        assert "exceeds trajectory.max_speed" in str(exc)
        return
    h = 1e-5
    t = np.linspace(1.0, 5.0, 801)[1:-1]
    # j is C0 only where a fade ends (the polynomial's 4th derivative jumps there): no
    # central difference straddles those instants
    t = t[np.min(np.abs(t[:, None] - np.array([1.0 + ramp, 5.0 - ramp])), axis=1) > 3 * h]
    exact = traj.evaluate(t)
    for i in range(3):
        num = (traj.evaluate(t + h)[i] - traj.evaluate(t - h)[i]) / (2 * h)
        scale = np.abs(exact[i + 1]).max() + 1e-12
        assert np.abs(num - exact[i + 1]).max() < 1e-4 * scale, i
    # at the wave's ends all four are the rest's (y_d at the start position, the rest 0),
    # and just inside they leave it continuously
    ends = traj.evaluate(np.array([1.0, 5.0]))
    assert np.all(ends[0] == 0.05) and np.all(ends[1:] == 0.0)
    near = traj.evaluate(np.array([1.0 + 1e-7, 5.0 - 1e-7]))
    for i in range(4):
        scale = np.abs(exact[i]).max() if i else 0.01
        assert np.abs(near[i] - ends[i]).max() < 1e-3 * scale, i


def test_a_chirp_sweeps_its_frequency_and_the_rest_is_static():
    traj = _wave_trajectory(frequency=0.5, frequency_end=4.0)
    t = np.linspace(1.6, 4.4, 28001)
    y = traj.evaluate(t)[0] - 0.05
    crossings = t[np.flatnonzero(np.diff(np.sign(y)) != 0)]
    periods = np.diff(crossings) * 2
    assert periods[0] > 2 * periods[-1]  # the frequency rises (1.0 to 3.5 Hz here)
    assert traj.static_phases() == [(0.0, 1.0, 0.05), (5.0, 6.0, 0.05), (7.0, 8.0, 0.0)]
    assert abs(y).max() <= 0.01 + 1e-12


def test_a_wave_is_checked_and_read_from_a_scenario():
    with pytest.raises(pn.ParameterError, match="moves and waves may not overlap"):
        _wave_trajectory(start=5.5)
    with pytest.raises(pn.ParameterError, match="outside the stroke"):
        _wave_trajectory(amplitude=0.25)
    with pytest.raises(pn.ParameterError, match="exceeds trajectory.max_speed"):
        _wave_trajectory(frequency=20.0, amplitude=0.01)
    with pytest.raises(pn.ParameterError, match="ramp = 3 s: at most half"):
        _wave_trajectory(ramp=3.0)
    scn = pn.load_scenario("paper-fig9")
    data = scn.to_dict()
    data["trajectory"]["waves"] = [{"start": "4 s", "duration": "6 s", "amplitude": "5 mm",
                                    "frequency": "0.5 Hz", "frequency_end": "3 Hz"}]
    from pneumadrive.experiments.scenario import Scenario

    chirped = Scenario.from_dict(data)
    assert chirped.trajectory.waves[0].frequency_end == 3.0
    again = Scenario.from_dict(chirped.to_dict())
    assert again.trajectory == chirped.trajectory
    exp = pn.run_scenario(chirped)
    assert exp.metrics["max_dynamic_error_measured_m"] > 0
    # the chirp's span is dynamic, not static: the static phases skip it
    starts = [p["t_start"] for p in exp.metrics["static_phases"]]
    assert 10.0 in [round(s, 3) for s in starts]
