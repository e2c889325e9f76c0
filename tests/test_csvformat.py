"""The compiled CSV writer gives exactly Python's '%.10g' bytes (what numpy.savetxt wrote)."""

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pneumadrive.io.csvformat import _format_rows, format_rows


def python_rows(rows: np.ndarray) -> bytes:
    line = ",".join(["%.10g"] * rows.shape[1]) + "\r\n"
    return "".join(line % tuple(r) for r in rows.tolist()).encode("ascii")


def fast_path(rows: np.ndarray) -> bool:
    buf = np.empty(rows.size * 18 + rows.shape[0] * 2, np.uint8)
    return _format_rows(np.ascontiguousarray(rows), buf) >= 0


SPECIAL = [0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, -1.0, 0.1, 1e-4, 9.9999999995e-5, 1e-5,
           123456789.5, 1234567890.5, 9999999999.5, 9999999999.0, 0.5, 2.5, 1.00000000005,
           5.044853424e-13, 1e-13, 9.99999999e-14, 1e9, 293.15, 507181.6225, 1.5e-5,
           99999.999995, 0.00099999999995, 1e-35, 1e10, 1e300, 5e-324]


def test_special_values():
    rows = np.array([SPECIAL, [-v for v in SPECIAL]])
    assert format_rows(rows) == python_rows(rows)


def test_ties_and_their_neighbours_on_the_exact_path():
    """Values whose 11th digit is exactly 5 in binary (k + 1/2 scaled by powers of two
    and ten), and the next doubles either side: half to even, as printf."""
    rng = np.random.default_rng(3)
    k = rng.integers(10**9, 10**10, size=4000).astype(float) + 0.5
    ties = k * 10.0 ** rng.integers(-12, 1, size=k.size)
    rows = np.column_stack([ties, np.nextafter(ties, 0), np.nextafter(ties, np.inf),
                            k, k / 2 ** rng.integers(1, 30, size=k.size)])
    assert fast_path(rows)
    assert format_rows(rows) == python_rows(rows)


def test_random_magnitudes_and_the_small_range():
    rng = np.random.default_rng(4)
    rows = rng.choice([-1.0, 1.0], size=(6000, 8)) * 10.0 ** rng.uniform(-34.9, 9.9, (6000, 8))
    assert fast_path(rows)
    assert format_rows(rows) == python_rows(rows)


def test_outside_the_range_falls_back_to_the_same_bytes():
    rows = np.array([[1.0, 2e10], [3e-40, 4.0]])
    assert not fast_path(rows)
    assert format_rows(rows) == python_rows(rows)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=12))
def test_any_double(values):
    rows = np.array([values])
    assert format_rows(rows) == python_rows(rows)


def test_result_csv_is_savetxt_bytes(tmp_path):
    """Result.to_csv over several blocks equals the header plus numpy.savetxt's lines."""
    import pneumadrive as pn

    bench = pn.default_bench()
    res = pn.simulate(bench, np.column_stack([np.full(45_000, 0.3), np.full(45_000, -0.3)]))
    path = res.to_csv(tmp_path / "ts.csv")
    table = np.column_stack([res.t] + [res.signals[n] for n in res.names])
    buf = io.BytesIO()
    np.savetxt(buf, table, fmt="%.10g", delimiter=",", newline="\r\n")
    header = ",".join(["t [s]"] + [f"{n} [{res.units[n]}]" for n in res.names]) + "\r\n"
    assert path.read_bytes() == header.encode() + buf.getvalue()
