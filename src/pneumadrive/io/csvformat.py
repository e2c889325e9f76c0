"""A compiled CSV writer: the bytes of C's (and Python's) ``%.10g``, at the disk's speed.

``numpy.savetxt`` formats every value with Python's ``%`` operator, about 0.45 us a value:
0.45 s for a 40 s run, 47 s for 4000 s. :func:`format_rows` writes the same bytes from
compiled code in a few tens of nanoseconds a value.

Rounding to 10 significant digits is exact, not approximated: the scaled value
``|x| 10^n`` (``n = 9 - X``, ``10^n`` exact in binary for ``0 <= n <= 22``) is formed as an
exact sum ``hi + lo`` by Dekker's product, and the rounding decision (half to even, as
C's printf on an exact binary value) is taken on that sum. For ``22 < n <= 44``
(``1e-35 <= |x| < 1e-13``) it is formed from two exact products and one rounded one, to
about 1e-22 of a unit of the last digit; a value that close to a tie is left undecided.
Values outside these ranges (``|x| >= 1e10``, ``|x| < 1e-35``) or undecided make their block
fall back to Python's formatting: rare in a time series, and still exact.
"""

from __future__ import annotations

import math

import numpy as np

from pneumadrive.jit.dispatcher import kernel

_P = 10  # significant digits: "%.10g"
_POW10 = np.array([float(10 ** k) for k in range(23)])  # exact in binary up to 10^22
_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode(), np.uint8).copy()
_SPLIT = 134217729.0  # 2^27 + 1, Dekker's splitter
#: the widest value: "-1.234567891e-100"
MAX_WIDTH = 17


@kernel
def _two_prod(a, b):
    """(hi, lo) with hi + lo = a * b exactly (Dekker, no FMA)."""
    p = a * b
    ca = _SPLIT * a
    ah = ca - (ca - a)
    al = a - ah
    cb = _SPLIT * b
    bh = cb - (cb - b)
    bl = b - bh
    err = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, err


@kernel
def _decimal(ax):
    """(m, X, ok): ax = m 10^(X - 9) rounded to ten digits (10^9 <= m < 10^10), half to
    even on the exact binary value; ok is False outside the exact path's range."""
    # the decimal exponent X of ax, estimated from the binary one (ax = f 2^e2, f in
    # [0.5, 1)), corrected on the exact product
    e2 = math.frexp(ax)[1]
    X = int(math.floor((e2 - 1) * 0.30102999566398120))
    hi = 0.0
    lo = 0.0
    for _ in range(6):
        n = _P - 1 - X
        if n < 0 or n > 44:
            return np.int64(0), X, False
        if n <= 22:  # exact
            hi, lo = _two_prod(ax, _POW10[n])
            exact = True
        else:  # two exact products and one rounded one: |error| < 2^-104 |ax 10^n|
            h1, l1 = _two_prod(ax, _POW10[22])
            hi, l2 = _two_prod(h1, _POW10[n - 22])
            lo = l2 + l1 * _POW10[n - 22]
            s = hi + lo
            lo = lo - (s - hi)
            hi = s
            exact = False
        if hi < 1e9 or (hi == 1e9 and lo < 0.0):
            X -= 1
        elif hi > 1e10 or (hi == 1e10 and lo >= 0.0):
            X += 1
        else:
            break
    if not exact and abs(lo) < 1e-18 and (hi == 1e9 or hi == 1e10):
        return np.int64(0), X, False  # too close to a power of ten to decide here
    fl = math.floor(hi)
    d = (hi - fl) - 0.5  # exact; |lo| < |d| whenever d != 0
    if d == 0.0 and not exact and abs(lo) < 1e-18:
        return np.int64(0), X, False  # too close to a tie to decide here
    m = np.int64(fl)
    if d > 0.0 or (d == 0.0 and lo > 0.0) or (d == 0.0 and lo == 0.0 and m % 2 == 1):
        m += 1
    if m == 10_000_000_000:
        m = np.int64(1_000_000_000)
        X += 1
    return m, X, True


@kernel(nogil=True)  # threads format blocks at once (Result.to_csv)
def _format_rows(rows, buf):
    """Each row of ``rows`` as a CSV line: every value ``'%.10g' % x``, comma separated,
    CRLF ended; the bytes written, or -1 where a value is outside the exact path.

    One function with the arrays local: a helper taking them would count their references
    on every value (numba's atomic increments, 30 ns a value)."""
    pos = 0
    digits = np.empty(_P, np.uint8)
    n, ncol = rows.shape
    for k in range(n):
        for j in range(ncol):
            if j:
                buf[pos] = 44  # ','
                pos += 1
            x = rows[k, j]
            if x != x:
                buf[pos] = 110  # nan
                buf[pos + 1] = 97
                buf[pos + 2] = 110
                pos += 3
                continue
            if math.copysign(1.0, x) < 0.0:
                buf[pos] = 45  # '-'
                pos += 1
            ax = abs(x)
            if ax == 0.0:
                buf[pos] = 48
                pos += 1
                continue
            if ax == math.inf:
                buf[pos] = 105  # inf
                buf[pos + 1] = 110
                buf[pos + 2] = 102
                pos += 3
                continue
            if ax >= 1e10 or ax < 1e-35:
                return -1
            m, X, ok = _decimal(ax)
            if not ok:
                return -1
            u = np.uint64(m)  # the ten digits, two at a time, most significant first
            for i in range(_P - 2, -1, -2):
                r = u % np.uint64(100)
                u //= np.uint64(100)
                digits[i] = _PAIRS[2 * r]
                digits[i + 1] = _PAIRS[2 * r + 1]
            last = _P - 1  # the last digit kept (trailing zeros removed)
            while last > 0 and digits[last] == 48:
                last -= 1
            if -4 <= X < _P:  # %g's fixed notation
                if X >= 0:
                    for i in range(X + 1):
                        buf[pos + i] = digits[i]
                    pos += X + 1
                    if last > X:
                        buf[pos] = 46  # '.'
                        pos += 1
                        for i in range(X + 1, last + 1):
                            buf[pos] = digits[i]
                            pos += 1
                else:
                    buf[pos] = 48
                    buf[pos + 1] = 46
                    pos += 2
                    for _ in range(-X - 1):
                        buf[pos] = 48
                        pos += 1
                    for i in range(last + 1):
                        buf[pos] = digits[i]
                        pos += 1
                continue
            buf[pos] = digits[0]  # scientific: d.ddde+XX
            pos += 1
            if last > 0:
                buf[pos] = 46
                pos += 1
                for i in range(1, last + 1):
                    buf[pos] = digits[i]
                    pos += 1
            buf[pos] = 101  # 'e'
            buf[pos + 1] = 45 if X < 0 else 43
            pos += 2
            e = -X if X < 0 else X
            if e >= 100:
                buf[pos] = 48 + e // 100
                pos += 1
                e %= 100
            buf[pos] = 48 + e // 10
            buf[pos + 1] = 48 + e % 10
            pos += 2
        buf[pos] = 13
        buf[pos + 1] = 10
        pos += 2
    return pos


def format_rows(rows: np.ndarray) -> bytes:
    """A 2-D float array as CSV bytes: exactly ``'%.10g'`` for each value, joined by
    commas, each row ended by CRLF (what ``numpy.savetxt(fmt="%.10g", delimiter=",",
    newline="\\r\\n")`` writes)."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    if rows.ndim != 2:
        raise ValueError(f"format_rows: a 2-D array, not {rows.ndim}-D")
    need = rows.shape[0] * (rows.shape[1] * (MAX_WIDTH + 1) + 2)
    buf = np.empty(need, np.uint8)
    n = _format_rows(rows, buf)
    if n >= 0:
        return buf[:n].tobytes()
    # a value outside the exact path's range: Python's own formatting, the same bytes
    line = ",".join(["%.10g"] * rows.shape[1]) + "\r\n"
    return "".join(line % tuple(r) for r in rows.tolist()).encode("ascii")
