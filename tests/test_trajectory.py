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
    with pytest.raises(pn.ParameterError, match=r"moves\[0\]: expected the keys start, duration, to"):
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


# --- constant-speed ramps ---------------------------------------------------------------

def _ramps(speeds=(0.01, -0.05), blend=0.2):
    """A Stribeck test: ramps at each speed, back and forth from -0.1 m."""
    data = {"start": "-0.1 m", "end": "60 s", "max_speed": "0.5 m/s", "moves": []}
    t, y = 1.0, -0.1
    for v in speeds:
        target = y + 0.15 if v > 0 else y - 0.15
        target = max(-0.2, min(0.2, target))
        data["moves"].append({"start": f"{t} s", "to": f"{target} m",
                              "speed": f"{abs(v)} m/s", "blend": f"{blend} s"})
        t += abs(target - y) / abs(v) + blend + 1.0
        y = target
    return Trajectory.from_dict(data, half_stroke=0.25)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(speed=st.floats(0.002, 0.3), blend=st.floats(0.05, 0.5), up=st.booleans())
def test_a_ramp_is_c3_at_its_speed_and_its_derivatives_are_its_own(speed, blend, up):
    """Between its blends a ramp runs at exactly its speed (a = j = 0); y, v, a, j are
    each other's derivatives (central differences) and continuous into the rest."""
    d = 0.2 if up else -0.2
    blend = min(blend, 0.5 * abs(d) / speed)
    move = Move(1.0, abs(d) / speed + blend, 0.1 + d if not up else -0.1 + d, blend)
    y0 = -0.1 if up else 0.1
    traj = Trajectory(y0, (move,), move.start + move.duration + 1.0, 0.5, 0.25)
    assert move.speed(y0) == pytest.approx(speed, rel=1e-12)
    t_end = move.start + move.duration
    cruise = np.linspace(1.0 + blend, t_end - blend, 101)[1:-1]
    y, v, a, j = traj.evaluate(cruise)
    assert np.all(v == pytest.approx(np.sign(d) * speed, rel=1e-12))
    assert np.all(a == 0.0) and np.all(j == 0.0)
    h = 1e-6 * blend
    t = np.linspace(1.0, t_end, 2001)[1:-1]
    t = t[np.min(np.abs(t[:, None] - np.array([1 + blend, t_end - blend])), axis=1) > 3 * h]
    exact = traj.evaluate(t)
    for i in range(3):
        num = (traj.evaluate(t + h)[i] - traj.evaluate(t - h)[i]) / (2 * h)
        scale = np.abs(exact[i + 1]).max() + 1e-12
        assert np.abs(num - exact[i + 1]).max() < 1e-4 * scale, i
    ends = traj.evaluate(np.array([1.0, t_end]))
    near = traj.evaluate(np.array([1.0 + 1e-9 * blend, t_end - 1e-9 * blend]))
    assert ends[0].tolist() == [y0, move.target] and np.all(ends[1:] == 0.0)
    for i in range(4):
        assert np.abs(near[i] - ends[i]).max() < 1e-6 * max(1.0, np.abs(exact[i]).max()), i
    for t0, t1, _ in traj.static_phases():  # the ramp is dynamic, the rest static
        assert t1 <= 1.0 or t0 >= t_end


def test_ramps_read_with_a_speed_round_trip_and_are_checked():
    traj = _ramps()
    m0, m1 = traj.moves
    assert m0.blend == 0.2 and m0.speed(-0.1) == pytest.approx(0.01)
    assert m1.speed(m0.target) == pytest.approx(0.05)
    again = Trajectory.from_dict(traj.to_dict(), half_stroke=0.25)
    assert again.moves == traj.moves or all(
        a.blend == b.blend and a.target == pytest.approx(b.target)
        and a.duration == pytest.approx(b.duration, rel=1e-9) for a, b in zip(again.moves,
                                                                              traj.moves))
    base = {"start": "0 m", "end": "20 s", "max_speed": "0.5 m/s"}
    for move, match in (
            ({"start": "1 s", "to": "0.1 m", "speed": "0.1 m/s"}, "and blend for a "
             "constant-speed ramp"),
            ({"start": "1 s", "to": "0.1 m", "speed": "0 m/s", "blend": "0.1 s"},
             r"speed = 0 m/s: must be > 0"),
            ({"start": "1 s", "to": "0.1 m", "duration": "2 s", "blend": "1.5 s"},
             r"blend = 1.5 s: must be in \(0, duration / 2 = 1\] s"),
            ({"start": "1 s", "to": "0.1 m", "speed": "0.8 m/s", "blend": "0.1 s"},
             "peak speed 0.8 m/s exceeds trajectory.max_speed")):
        with pytest.raises(pn.ParameterError, match=match):
            Trajectory.from_dict({**base, "moves": [move]}, half_stroke=0.25)


def test_a_ramp_scenario_runs_and_slides_at_its_speed():
    """paper-fig9 with its moves replaced by two ramps: the carriage slides at the ramp's
    speed in the middle of each (the measured friction there is one Stribeck point)."""
    from pneumadrive.experiments.scenario import Scenario

    data = pn.load_scenario("paper-fig9").to_dict()
    data["trajectory"] = _ramps(speeds=(0.02, -0.1)).to_dict()
    data["trajectory"]["end"] = "25 s"
    exp = pn.run_scenario(Scenario.from_dict(data))
    res = exp.result
    m0 = exp.scenario.trajectory.moves[0]
    mid = (res.t > m0.start + m0.blend + 1.0) & (res.t < m0.start + m0.duration - m0.blend)
    assert np.median(res["v"][mid]) == pytest.approx(0.02, rel=0.1)


# --- a reference read from a file ---------------------------------------------------------

def _write_reference(path, t, y, header="t [s],y_d [m]"):
    np.savetxt(path, np.column_stack([t, y]), delimiter=",", header=header, comments="",
               fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def fig9_file(tmp_path_factory):
    """paper-fig9's reference sampled at 1 kHz, as a user's CSV."""
    scn = pn.load_scenario("paper-fig9")
    t = np.arange(40001) * 1e-3
    return scn, _write_reference(tmp_path_factory.mktemp("ref") / "ref.csv", t,
                                 scn.trajectory.evaluate(t)[0])


def _from_file(scn, path, **more):
    from pneumadrive.experiments.scenario import Scenario

    data = scn.to_dict()
    data["trajectory"] = {"file": str(path), "max_speed": "0.5 m/s", **more}
    return Scenario.from_dict(data)


def test_a_sampled_reference_is_the_trajectory_it_sampled(fig9_file):
    """Read back, the samples of the moves' polynomial give the polynomial again between
    them (their holds exact, the spline a least-squares fit on a knot every 10 samples),
    and the static phases are the trajectory's."""
    scn, path = fig9_file
    traj = _from_file(scn, path).trajectory
    t = np.linspace(0.0, 40.0, 400_001)
    exact, mine = scn.trajectory.evaluate(t), traj.evaluate(t)
    for i, tol in enumerate((1e-12, 1e-9, 1e-8, 1e-6)):
        scale = np.abs(exact[i]).max()
        assert np.abs(mine[i] - exact[i]).max() <= tol * scale, i
    np.testing.assert_allclose(traj.static_phases(), scn.trajectory.static_phases(),
                               rtol=0, atol=1e-9)
    for t0, t1, y in traj.static_phases():  # exactly static
        inside = (t >= t0) & (t <= t1)
        assert np.all(mine[0, inside] == y) and np.all(mine[1:, inside] == 0.0)
    assert traj.total_displacement == pytest.approx(0.25)
    assert hash(traj) == hash(_from_file(scn, path).trajectory)  # a cache key


def test_a_sampled_reference_gives_the_trajectorys_campaign(fig9_file):
    """The run on the file's reference is the run on the moves to the last bits of y_d
    only, and stick-slip makes last bits other slip times: over 24 seeds the medians of
    the errors and slips agree (measured: max dynamic error 0.99 and 1.01 mm, mean static
    0.180 and 0.173 mm, slips 40.5 and 36)."""
    scn, path = fig9_file
    recorded = _from_file(scn, path)
    rows = {}
    for name, s in (("moves", scn), ("file", recorded)):
        runs = [pn.run_scenario(s.replace(**{"sensors.seed": seed})).metrics
                for seed in range(1, 25)]
        rows[name] = {k: np.median([float(len(m[k]) if isinstance(m[k], list) else m[k])
                                    for m in runs])
                      for k in ("max_dynamic_error_m", "mean_static_error_m", "slip_events")}
    for key, tol in (("max_dynamic_error_m", 0.10), ("mean_static_error_m", 0.10),
                     ("slip_events", 0.25)):
        assert rows["file"][key] == pytest.approx(rows["moves"][key], rel=tol), key


def test_a_reference_file_from_the_command_line_and_its_round_trip(fig9_file, tmp_path):
    """A scenario file naming its reference file relative to itself runs from the command
    line; the scenario its metrics.json records names it so that it loads again."""
    from pneumadrive.cli.commands import main
    from pneumadrive.experiments.scenario import _toml

    scn, path = fig9_file
    (tmp_path / "refs").mkdir()
    (tmp_path / "refs" / "mine.csv").write_bytes(path.read_bytes())
    data = scn.to_dict()
    data["trajectory"] = {"file": "refs/mine.csv", "max_speed": "0.5 m/s", "end": "15 s"}
    (tmp_path / "mine.toml").write_text(_toml(data), encoding="utf-8")
    assert main(["run", str(tmp_path / "mine.toml"), "--sensors", "ideal",
                 "--out", str(tmp_path / "out")]) == 0
    import json

    from pneumadrive.experiments.scenario import Scenario

    recorded = json.loads((tmp_path / "out" / "metrics.json").read_text())["run"]["scenario"]
    assert recorded["trajectory"]["file"] == str((tmp_path / "refs" / "mine.csv").resolve())
    again = Scenario.from_dict(recorded)
    assert again.trajectory.recorded == _from_file(scn, path).trajectory.recorded
    assert again.trajectory.end == 15.0


def test_a_noisy_reference_keeps_a_bounded_jerk(tmp_path):
    """A reference with 0.1 um of noise on its motion: the least-squares spline does not
    turn the noise into jerk (below twice the clean move's peak)."""
    scn = pn.load_scenario("paper-fig9")
    t = np.arange(16001) * 1e-3
    y = scn.trajectory.evaluate(t)[0]
    moving = np.zeros(t.size, bool)
    for t0, t1, _ in scn.trajectory.static_phases():
        moving |= (t >= t0) & (t <= t1)
    moving = ~moving
    y = y + np.where(moving, 1e-7 * np.random.default_rng(3).standard_normal(t.size), 0.0)
    traj = _from_file(scn, _write_reference(tmp_path / "noisy.csv", t, y)).trajectory
    j = traj.evaluate(np.linspace(0, 16, 64001))[3]
    assert np.abs(j).max() < 2 * np.abs(scn.trajectory.evaluate(np.linspace(0, 16, 64001))[3]).max()


@pytest.mark.parametrize("rows, header, more, match", [
    ("0,0\n1,0\n", "t [s],y [m]", {}, r"no column 'y_d \[m\]'"),
    ("0,0\n1,0\n2,0\n", "t [ms],y_d [m]", {}, r"column 't \[ms\]': expected 't \[s\]'"),
    ("0,0\n1,0\n1,0\n", "t [s],y_d [m]", {}, r"line 4: t = 1.0 s does not increase"),
    ("0,0\n1,abc\n2,0\n", "t [s],y_d [m]", {}, r"line 3, column 'y_d \[m\]': 'abc' is not a"),
    ("0,0\n0.01,0.001\n0.02,0.002\n1,0.002\n", "t [s],y_d [m]", {}, "must start at rest"),
    ("0,0\n1,0\n1.01,0.001\n", "t [s],y_d [m]", {}, "must end at rest"),
    ("0,0\n1,0\n1.2,0.2\n3,0.2\n", "t [s],y_d [m]", {}, "exceeds trajectory.max_speed"),
    ("0,0\n1,0\n3,0.3\n5,0.3\n", "t [s],y_d [m]", {}, "outside the stroke"),
    ("0,0\n1,0\n2,0\n", "t [s],y_d [m]", {"start": "0 m"}, "trajectory.start: not with "
     "trajectory.file"),
])
def test_a_bad_reference_file_is_a_one_line_error(tmp_path, rows, header, more, match):
    path = tmp_path / "r.csv"
    path.write_text(header + "\n" + rows, encoding="utf-8")
    with pytest.raises(pn.ParameterError, match=match) as info:
        _from_file(pn.load_scenario("paper-fig9"), path, **more)
    assert "\n" not in str(info.value)
