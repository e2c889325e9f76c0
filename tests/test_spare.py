"""Memory a dropped run held serves the next run (pneumadrive.spare); memory a caller
still holds is never written."""

import numpy as np

import pneumadrive as pn
from pneumadrive.spare import Spare


def test_the_spare_array_is_reused_only_when_nobody_holds_it():
    pool = Spare()
    a = pool.get(3, lambda: np.zeros(3))
    view = a[1:]
    b = pool.get(3, lambda: np.ones(3))        # a view of a is held: a new array
    assert b is not a and b[0] == 1.0 and a[0] == 0.0
    del a, view
    c = pool.get(3, lambda: np.full(3, 2.0))   # b is still held (as b): new again
    assert c is not b and c[0] == 2.0
    del b
    d_id = id(c)
    del c
    d = pool.get(3, lambda: np.full(3, 3.0))   # nobody holds the last one: it serves
    assert id(d) == d_id and d[0] == 2.0
    del d
    pool.get(4, lambda: np.zeros(4))           # another key: the only one kept (keep=1)
    assert pool.get(3, lambda: np.full(3, 4.0))[0] == 4.0


def test_a_run_never_writes_into_the_result_its_caller_holds():
    scn = pn.load_scenario("paper-fig10")
    first = pn.run_scenario(scn).result
    kept = {name: first[name].copy() for name in first.names}
    second = pn.run_scenario(scn.with_sensors(scn.sensors.with_seed(7))).result
    for name in first.names:
        assert np.array_equal(first[name], kept[name]), name
        assert not np.shares_memory(first[name], second[name]), name
    assert not np.array_equal(first["y_meas"], second["y_meas"])  # another seed: other data


def test_a_dropped_result_s_memory_serves_the_next_run():
    scn = pn.load_scenario("paper-fig10")
    import weakref

    result = pn.run_scenario(scn).result
    expected = {name: result[name].copy() for name in result.names}
    table = weakref.ref(result["y"].base)           # the recorded table the rows view
    del result
    again = pn.run_scenario(scn).result
    assert table() is not None and again["y"].base is table()  # the same, filled again
    for name in again.names:                         # and the same run, to the bit
        assert np.array_equal(again[name], expected[name]), name
