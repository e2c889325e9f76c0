"""What a campaign varies: parameter specs and the designs that combine them.

A spec (``--set NAME=SPEC``) is one of

- a value: ``0.3 mm``, ``140``, ``lugre``;
- a list: ``126 N,140 N,160 N``;
- a range of ``count`` values, ends included: ``80:200:4`` (``80 s/m:200 s/m:4``);
- a distribution, for the random and Latin-hypercube designs: ``uniform(a,b)``,
  ``normal(m,s)``, ``lognormal(median,s)`` (log-normal: median * exp(s z)), each with
  optional bounds ``normal(m,s,lo,hi)`` (truncated: drawn inside [lo, hi]).

Numbers may carry units; they are turned into SI here and checked against the
parameter's own unit when the scenario takes them (:meth:`Scenario.replace`).

Designs: ``grid`` (every combination of the values), ``random`` (``samples`` draws) and
``lhs`` (a Latin hypercube of ``samples`` points, :mod:`scipy.stats.qmc`), each point
run once per noise seed. Draws come from NumPy's PCG64 seeded with the campaign's
``design_seed``: the same command gives the same design.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.units import _UNITS

DESIGNS = ("grid", "random", "lhs")
DISTRIBUTIONS = ("uniform", "normal", "lognormal")

# a unit's spelling -> (its SI unit, the factor to it)
_SPELLED = {spelled: (si, factor) for si, table in _UNITS.items()
            for spelled, factor in table.items() if spelled}


def _number(name: str, token: str):
    """A token as an SI number with its SI unit ('' for a bare number), or the text."""
    text = token.strip()
    head, _, tail = text.partition(" ")
    try:
        value = float(head)
    except ValueError:
        return text, None
    tail = tail.strip()
    if not tail:
        try:
            return int(head), ""  # an integer stays one (substeps, seeds, grid sizes)
        except ValueError:
            return value, ""
    if tail not in _SPELLED:
        # a unit of the scenario's own reading (pint's "101.5 psi", a gauge "6 barg"):
        # the value goes to it as written, which names what is wrong with it
        return text, None
    si, factor = _SPELLED[tail]
    return value * factor, si


def _value(number, unit):
    """What the scenario is given: an SI number with its SI unit, so that the parameter
    checks the dimension."""
    if unit is None or unit == "" or unit == "1":
        return number
    return f"{number!r} {unit}"


@dataclass(frozen=True)
class Values:
    """A finite set of values (a value, a list, a range)."""

    name: str
    values: tuple



@dataclass(frozen=True)
class Distribution:
    """A distribution of an SI number, optionally truncated to [lo, hi]."""

    name: str
    kind: str
    a: float
    b: float
    unit: str
    lo: float = -math.inf
    hi: float = math.inf

    def _frozen(self):
        from scipy import stats

        if self.kind == "uniform":
            return stats.uniform(self.a, self.b - self.a)
        if self.kind == "normal":
            return stats.norm(self.a, self.b)
        return stats.lognorm(self.b, scale=self.a)

    def mass(self) -> float:
        """The probability the bounds [lo, hi] hold."""
        dist = self._frozen()
        return float(dist.cdf(self.hi) - dist.cdf(self.lo))

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The quantile function, on the truncation's range of probabilities (kept inside
        the bounds where the tail's round-off would step out)."""
        dist = self._frozen()
        c_lo, c_hi = dist.cdf(self.lo), dist.cdf(self.hi)
        return np.clip(dist.ppf(c_lo + u * (c_hi - c_lo)), self.lo, self.hi)


_DIST = re.compile(r"^\s*(\w+)\s*\((.*)\)\s*$")


def max_runs() -> int:
    """The most runs a campaign may have: 100 000 (about 40 minutes of paper-fig10 on two
    cores), or ``PNEUMADRIVE_MAX_RUNS``."""
    import os

    text = os.environ.get("PNEUMADRIVE_MAX_RUNS", "100000")
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ParameterError(f"PNEUMADRIVE_MAX_RUNS = {text!r}: expected an integer >= 1")
    return value


def too_many(what: str, n: int) -> None:
    """Refuse ``n`` runs (or points) above :func:`max_runs`, before anything is allocated."""
    limit = max_runs()
    if n > limit:
        raise ParameterError(f"{what}: {n} runs, more than the limit of {limit} (set "
                             "PNEUMADRIVE_MAX_RUNS to raise it)")


def parse_spec(name: str, spec) -> Values | Distribution:
    """Parse one ``NAME=SPEC`` (see the module's doc)."""
    if not isinstance(spec, str):
        return Values(name, (spec,))
    m = _DIST.match(spec)
    if m and m.group(1) in DISTRIBUTIONS:
        kind = m.group(1)
        parts = [_number(name, p) for p in m.group(2).split(",")]
        if len(parts) not in (2, 4) or any(u is None for _, u in parts):
            raise ParameterError(f"--set {name}={spec}: {kind}(a,b) or {kind}(a,b,lo,hi) "
                                 "with numbers")
        units = {u for _, u in parts if u}
        if len(units) > 1:
            raise ParameterError(f"--set {name}={spec}: mixed units {sorted(units)}")
        nums = [v for v, _ in parts]
        if any(isinstance(v, float) and math.isnan(v) for v in nums) or \
                not all(math.isfinite(v) for v in nums[:2]):
            raise ParameterError(f"--set {name}={spec}: {kind}'s parameters must be finite")
        a, b = nums[0], nums[1]
        lo, hi = (nums[2], nums[3]) if len(nums) == 4 else (-math.inf, math.inf)
        if kind == "uniform" and not a < b:
            raise ParameterError(f"--set {name}={spec}: uniform(a,b) needs a < b")
        if kind != "uniform" and not b > 0:
            raise ParameterError(f"--set {name}={spec}: {kind} needs a spread > 0")
        if kind == "lognormal" and not a > 0:
            raise ParameterError(f"--set {name}={spec}: lognormal needs a median > 0")
        if not lo < hi:
            raise ParameterError(f"--set {name}={spec}: bounds need lo < hi")
        dist = Distribution(name, kind, a, b, units.pop() if units else "", lo, hi)
        mass = dist.mass()
        if not mass > 1e-9:
            raise ParameterError(f"--set {name}={spec}: the bounds hold a probability of "
                                 f"{mass:.2g} of {kind}({a:g}, {b:g}) (SI): nothing to draw")
        return dist
    if m:
        raise ParameterError(f"--set {name}={spec}: unknown distribution {m.group(1)!r}; "
                             f"one of {DISTRIBUTIONS}")
    if spec.count(":") == 2 and "," not in spec:
        start, stop, count = spec.split(":")
        (a, ua), (b, ub) = _number(name, start), _number(name, stop)
        try:
            n = int(count)
        except ValueError:
            n = 0
        if ua is None or ub is None or n < 1 or (ua and ub and ua != ub):
            raise ParameterError(f"--set {name}={spec}: a range is start:stop:count, numbers "
                                 "with one unit of the built-in table (e.g. bar, mm, N) and a "
                                 "count >= 1")
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ParameterError(f"--set {name}={spec}: a range needs finite ends")
        too_many(f"--set {name}={spec}", n)
        unit = ua or ub
        grid = np.linspace(a, b, n)
        if isinstance(a, int) and isinstance(b, int) and not unit and np.all(grid == np.round(grid)):
            return Values(name, tuple(int(v) for v in grid))
        return Values(name, tuple(_value(float(v), unit) for v in grid))
    values = []
    for token in spec.split(","):
        number, unit = _number(name, token)
        values.append(number if unit is None else _value(number, unit))
    return Values(name, tuple(values))


@dataclass(frozen=True)
class Point:
    """One point of a design: the changes to the scenario (dotted name -> value)."""

    changes: tuple[tuple[str, object], ...]

    def as_dict(self) -> dict:
        return dict(self.changes)


def design_points(specs: list[Values | Distribution], *, design: str = "grid",
                  samples: int | None = None, design_seed: int = 0) -> list[Point]:
    """The points of a design over the specs (see the module's doc)."""
    if design not in DESIGNS:
        raise ParameterError(f"--design = {design!r}: must be one of {DESIGNS}")
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ParameterError("--set: a parameter is given twice")
    if design == "grid":
        dists = [s.name for s in specs if isinstance(s, Distribution)]
        if dists:
            raise ParameterError(f"--set {dists[0]}: a distribution needs --design random or lhs")
        if samples is not None:
            raise ParameterError("--samples: only with --design random or lhs")
        too_many("--set", math.prod(len(s.values) for s in specs))
        combos = itertools.product(*(s.values for s in specs)) if specs else [()]
        return [Point(tuple(zip(names, c))) for c in combos]
    if (samples is None or isinstance(samples, bool) or not isinstance(samples, int)
            or samples < 1):
        raise ParameterError(f"--samples: required (an integer >= 1) with --design {design}")
    too_many(f"--samples {samples}", samples)
    if isinstance(design_seed, bool) or not isinstance(design_seed, int) or design_seed < 0:
        raise ParameterError(f"--design-seed = {design_seed!r}: must be an integer >= 0")
    rng = np.random.Generator(np.random.PCG64(design_seed))
    if design == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=max(len(specs), 1), seed=rng).random(samples)
    else:
        u = rng.random((samples, max(len(specs), 1)))
    columns = []
    for j, s in enumerate(specs):
        if isinstance(s, Distribution):
            columns.append([_value(float(v), s.unit) for v in s.ppf(u[:, j])])
        else:  # a finite set: each value equally likely
            idx = np.minimum((u[:, j] * len(s.values)).astype(int), len(s.values) - 1)
            columns.append([s.values[i] for i in idx])
    return [Point(tuple((n, columns[j][i]) for j, n in enumerate(names)))
            for i in range(samples)]


def si_value(value):
    """The SI number of a design value (``"0.0003 m"`` -> 3e-4), or the value itself."""
    if isinstance(value, str):
        number, unit = _number("", value)
        return number if unit is not None else value
    return value
