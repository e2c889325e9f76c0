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
