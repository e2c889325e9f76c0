"""Friction tests: the friction a recording shows, and seal friction fitted to it.

In a friction test the carriage is moved by something else (a test machine), so the
friction is what the bench's force balance leaves (docs/MODEL.md, Eq. 11):

    F_f = S_P p_P - S_N p_N - P_atm (S_P - S_N) - F_ext - M a - b v

with F_ext the force measured on the rod (sign of ``load.external_load``), v and a the
carriage's velocity and acceleration, estimated from the recorded position by a local
quadratic fit over a window of time (which takes irregular samples as they come).

Seal friction (:class:`SealFriction`): a seal's lips are pressed on the bore by their
preload and by the pressure of the chamber each lip faces, and dry friction is a friction
coefficient times that normal force. Its static and Coulomb forces therefore grow
linearly with the chambers' gauge pressures, differently in each direction of motion
(a lip is shaped for one direction):

    F_s,d = F_s0,d + k_sP,d (p_P - P_atm) + k_sN,d (p_N - P_atm)
    F_c,d = F_c0,d + k_cP,d (p_P - P_atm) + k_cN,d (p_N - P_atm)      d = + or -

sliding as Tustin/Stribeck friction between them, ``s (F_c + (F_s - F_c) exp(-c |v|))``,
plus the bench's viscous term. The shipped tests (a 25.7 mm cylinder, O-ring and X-ring
seals at 1 to 7 bar) show it: the median sliding friction grows from 3.4 to 6.0 N (+y)
and 5.9 to 9.8 N (-y) for the O-ring. A chamber vented in every test pins no pressure
coefficient of its own: those are left out of the fit and said so.

The fit (:func:`fit_friction_tests`) has two stages, each fitting what the data pin best:
the static forces from the breakaway peaks (the largest friction right after each
reversal), a linear least-squares fit; then the Coulomb forces, the Stribeck constant
and the viscous coefficient from the sliding samples, a nonlinear one. Standard errors
come from each stage's Jacobian, scaled by its residual variance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumadrive.calibration.recording import Recording
from pneumadrive.errors import ParameterError
from pneumadrive.jit.dispatcher import kernel

#: half-width of the window the velocity and acceleration are fitted over [s]
WINDOW = 0.03
#: slower than this [m/s] is not sliding, for the Coulomb fit
SLIDING = 2e-3
#: a breakaway is sought this long after a reversal [s]
BREAKAWAY_WINDOW = 0.4


def local_fit(t: np.ndarray, y: np.ndarray, half_width: float = WINDOW, at=None,
              degree: int = 2):
    """(value, slope, twice the curvature) at the samples ``at`` (default all): of a
    polynomial of ``degree`` (2 or 3) fitted by least squares to the samples within
    ``half_width`` of each (the nearest five where fewer are that close). Irregular
    samples are taken as they come."""
    n = t.size
    at = np.arange(n) if at is None else np.asarray(at, dtype=np.int64)
    lo = np.searchsorted(t, t[at] - half_width, side="left")
    hi = np.searchsorted(t, t[at] + half_width, side="right")
    out = np.empty((3, at.size))
    for j, i in enumerate(at):
        j0, j1 = lo[j], hi[j]
        if j1 - j0 < 5:
            j0, j1 = max(0, min(i - 2, n - 5)), min(n, max(i + 3, 5))
        dt = t[j0:j1] - t[i]
        basis = np.stack([dt ** k for k in range(degree + 1)], axis=1)
        coef, *_ = np.linalg.lstsq(basis, y[j0:j1], rcond=None)
        out[:, j] = coef[0], coef[1], 2.0 * coef[2]
    return out[0], out[1], out[2]


def motion(t: np.ndarray, y: np.ndarray, half_width: float = WINDOW):
    """Velocity and acceleration at each sample (:func:`local_fit` of the position)."""
    _, v, a = local_fit(t, y, half_width)
    return v, a


@dataclass(frozen=True)
class FrictionSamples:
    """What a friction test shows: at each sample, the velocity [m/s], the chambers'
    gauge pressures [Pa] and the friction force [N] the force balance leaves."""

    name: str
    t: np.ndarray
    v: np.ndarray
    gauge_p: np.ndarray
    gauge_n: np.ndarray
    friction: np.ndarray

    def pressure(self) -> float:
        """The test's typical gauge pressure of chamber P [Pa] (its median)."""
        return float(np.median(self.gauge_p))


#: friction_samples already computed: (id of the recording, bench) -> (the recording,
#: its samples); the recording is held so that its id is not another's. The fits of a
#: comparison (three models, each pressure left out) take the same tests many times.
_SAMPLES: dict = {}


def friction_samples(recording: Recording, bench) -> FrictionSamples:
    """The force balance of a friction test on ``bench`` (its areas, mass, viscous
    coefficient and atmospheric pressure)."""
    key = (id(recording), bench)
    hit = _SAMPLES.get(key)
    if hit is not None and hit[0] is recording:
        return hit[1]
    samples = _friction_samples(recording, bench)
    if len(_SAMPLES) >= 64:
        _SAMPLES.clear()
    _SAMPLES[key] = (recording, samples)
    return samples


def _friction_samples(recording: Recording, bench) -> FrictionSamples:
    if recording.kind != "friction":
        raise ParameterError(f"{recording.path}: a {recording.kind} recording, not a "
                             "friction test (t [s], y_meas [m], F_ext_meas [N], ...)")
    c, atm = bench.cylinder, bench.supply.atmospheric_pressure
    n = recording.t.size
    p_p = recording["p_P_meas"] if "p_P_meas" in recording else np.full(n, atm)
    p_n = recording["p_N_meas"] if "p_N_meas" in recording else np.full(n, atm)
    v, a = motion(recording.t, recording["y_meas"])
    applied = c.area_p * p_p - c.area_n * p_n - atm * (c.area_p - c.area_n)
    friction = (applied - recording["F_ext_meas"] - bench.load.mass * a
                - bench.load.viscous_friction * v)
    return FrictionSamples(recording.name, recording.t, v, p_p - atm, p_n - atm, friction)


# --- seal friction -----------------------------------------------------------------------

#: the seal model's parameters, in the order of :meth:`SealFriction.vector`, with units
SEAL_PARAMETERS = {
    "static_force_pos": "N", "static_gain_pos_p": "N/Pa", "static_gain_pos_n": "N/Pa",
    "static_force_neg": "N", "static_gain_neg_p": "N/Pa", "static_gain_neg_n": "N/Pa",
    "coulomb_force_pos": "N", "coulomb_gain_pos_p": "N/Pa", "coulomb_gain_pos_n": "N/Pa",
    "coulomb_force_neg": "N", "coulomb_gain_neg_p": "N/Pa", "coulomb_gain_neg_n": "N/Pa",
    "stribeck_constant": "s/m", "viscous_friction": "N s/m",
}


@dataclass(frozen=True)
class SealFriction:
    """Seal friction (see the module's docstring): forces at zero gauge pressure [N],
    their growth with each chamber's gauge pressure [N/Pa], by direction; the Stribeck
    constant [s/m] and the viscous coefficient [N s/m]."""

    static_force_pos: float
    static_gain_pos_p: float
    static_gain_pos_n: float
    static_force_neg: float
    static_gain_neg_p: float
    static_gain_neg_n: float
    coulomb_force_pos: float
    coulomb_gain_pos_p: float
    coulomb_gain_pos_n: float
    coulomb_force_neg: float
    coulomb_gain_neg_p: float
    coulomb_gain_neg_n: float
    stribeck_constant: float
    viscous_friction: float

    def _affine(self, kind: str, direction: int, gauge_p, gauge_n):
        side = "pos" if direction > 0 else "neg"
        return (getattr(self, f"{kind}_force_{side}")
                + getattr(self, f"{kind}_gain_{side}_p") * gauge_p
                + getattr(self, f"{kind}_gain_{side}_n") * gauge_n)

    def static(self, direction: int, gauge_p, gauge_n):
        """F_s [N] (a magnitude) for breakaway in ``direction`` (+1, -1)."""
        return self._affine("static", direction, gauge_p, gauge_n)

    def coulomb(self, direction: int, gauge_p, gauge_n):
        """F_c [N] (a magnitude) sliding in ``direction`` (+1, -1)."""
        return self._affine("coulomb", direction, gauge_p, gauge_n)

    def sliding(self, v, gauge_p, gauge_n):
        """The friction force [N] sliding at v [m/s] (v != 0), with the viscous term."""
        v = np.asarray(v, dtype=float)
        pos = v > 0
        fs = np.where(pos, self.static(1, gauge_p, gauge_n), self.static(-1, gauge_p, gauge_n))
        fc = np.where(pos, self.coulomb(1, gauge_p, gauge_n),
                      self.coulomb(-1, gauge_p, gauge_n))
        dry = fc + (fs - fc) * np.exp(-self.stribeck_constant * np.abs(v))
        return np.sign(v) * dry + self.viscous_friction * v

    def as_dict(self) -> dict[str, float]:
        """The parameters by name, in SI units."""
        return {name: getattr(self, name) for name in SEAL_PARAMETERS}


@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: its value, unit, standard error and 95 % interval."""

    value: float
    unit: str
    stderr: float
    pinned: bool = True
    why: str = ""

    @property
    def interval(self) -> tuple[float, float]:
        return (self.value - 1.96 * self.stderr, self.value + 1.96 * self.stderr)


@dataclass(frozen=True)
class FrictionFit:
    """Seal friction fitted to friction tests: the model, each parameter's estimate,
    the breakaway peaks and sliding samples it was fitted to, and the residuals."""

    model: SealFriction
    estimates: dict[str, Estimate]
    rms_sliding: float
    rms_breakaway: float
    breakaways: list = field(repr=False)
    tests: list = field(repr=False)
    #: correlations of the estimates, in the order of SEAL_PARAMETERS (within each
    #: stage; 0 across stages and for parameters not fitted)
    correlation: np.ndarray = field(repr=False, default=None)

    def unpinned(self) -> dict[str, str]:
        """The parameters the data cannot pin, with why."""
        return {k: e.why for k, e in self.estimates.items() if not e.pinned}

    def bench(self, bench):
        """``bench`` with this seal friction (``friction.model = "seal"``): the fitted
        forces, gains and Stribeck constant, and the fitted viscous term added to the
        bench's (the force balance took the bench's out before fitting)."""
        m = self.model
        changes = {"friction.model": "seal",
                   "load.viscous_friction": bench.load.viscous_friction + m.viscous_friction,
                   "friction.stribeck_constant": m.stribeck_constant}
        for name, value in m.as_dict().items():
            if name.startswith(("static_", "coulomb_")):
                # a force at zero gauge pressure below 0 is held at 0 (the plug-in keeps
                # every force at 0 or above anyway; the gains are kept as fitted)
                changes[f"friction.{name}"] = max(value, 0.0) if "_force_" in name else value
        # a Coulomb force above its static one is held at it, as the plug-in does
        for side in ("pos", "neg"):
            changes[f"friction.coulomb_force_{side}"] = min(
                changes[f"friction.coulomb_force_{side}"], changes[f"friction.static_force_{side}"])
        return bench.replace(**changes)


def breakaway_peaks(samples: FrictionSamples, window: float = BREAKAWAY_WINDOW):
    """(direction, gauge_p, gauge_n, force) of each breakaway: after each reversal of the
    motion, the largest friction in the new direction before the carriage has slid for
    ``window`` seconds."""
    s = np.sign(samples.v)
    moving = np.flatnonzero(np.abs(samples.v) > SLIDING)
    peaks = []
    if moving.size < 2:
        return peaks
    # a reversal: consecutive moving samples of opposite signs
    sign = s[moving]
    turns = np.flatnonzero(sign[1:] != sign[:-1])
    for k in turns:
        start = moving[k]                 # last sample moving the old way
        direction = int(sign[k + 1])
        end = np.searchsorted(samples.t, samples.t[moving[k + 1]] + window, side="right")
        seg = slice(start, max(end, start + 1))
        force = direction * samples.friction[seg]
        j = start + int(np.argmax(force))
        peaks.append((direction, float(samples.gauge_p[j]), float(samples.gauge_n[j]),
                      float(force.max())))
    return peaks


#: a chamber whose gauge pressure spans less than this over all tests pins no coefficient [Pa]
PRESSURE_SPAN = 0.2e5


def _span(tests: list[FrictionSamples], chamber: str) -> float:
    values = np.concatenate([getattr(t, f"gauge_{chamber}") for t in tests])
    return float(values.max() - values.min())


def fit_friction_tests(recordings, bench, *, pressure_dependent: bool = True) -> FrictionFit:
    """Fit :class:`SealFriction` to friction tests (``Recording`` objects of kind
    ``"friction"``) on ``bench``; see the module's docstring for the method. With
    ``pressure_dependent=False`` the gains stay at zero: the stick model's constant
    forces, fitted the same way (to compare the two, :func:`compare_friction_models`)."""
    from scipy.optimize import least_squares

    tests = [friction_samples(r, bench) for r in recordings]
    if not tests:
        raise ParameterError("fit_friction_tests: no friction test given")
    spans = {c: _span(tests, c) for c in ("p", "n")}
    chambers = [c for c in ("p", "n") if spans[c] >= PRESSURE_SPAN and pressure_dependent]
    dropped = {c: ("the stick model: forces that do not depend on the pressures"
                   if not pressure_dependent else
                   f"chamber {c.upper()}'s pressure spans {spans[c] / 1e5:.2g} bar over the "
                   f"tests (less than {PRESSURE_SPAN / 1e5:g} bar; vented?): its effect cannot "
                   "be told from the force at zero pressure") for c in ("p", "n")
               if c not in chambers}
    estimates: dict[str, Estimate] = {}
    values: dict[str, float] = {}
    order = list(SEAL_PARAMETERS)
    correlation = np.eye(len(order))

    def correlate(names, cov):
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            block = np.where(np.outer(sd, sd) > 0, cov / np.outer(sd, sd), 0.0)
        idx = [order.index(n) for n in names]
        correlation[np.ix_(idx, idx)] = block

    # stage 1: static forces from the breakaway peaks, a line in the pressures per side
    peaks = [p for t in tests for p in breakaway_peaks(t)]
    res_static = []
    for direction, side in ((1, "pos"), (-1, "neg")):
        rows = [p for p in peaks if p[0] == direction]
        names = [f"static_force_{side}"] + [f"static_gain_{side}_{c}" for c in chambers]
        if len(rows) < len(names) + 1:
            raise ParameterError(f"friction tests: {len(rows)} breakaways towards "
                                 f"{'+' if direction > 0 else '-'}y; the fit needs at least "
                                 f"{len(names) + 1} (tests that reverse the motion)")
        gp = np.array([r[1] for r in rows])
        gn = np.array([r[2] for r in rows])
        f = np.array([r[3] for r in rows])
        basis = np.stack([np.ones_like(f)] + [gp if c == "p" else gn for c in chambers], axis=1)
        coef, *_ = np.linalg.lstsq(basis, f, rcond=None)
        resid = f - basis @ coef
        res_static.append(resid)
        dof = max(len(f) - len(coef), 1)
        cov = np.linalg.pinv(basis.T @ basis) * (resid @ resid) / dof
        correlate(names, cov)
        for name, value, var in zip(names, coef, np.diag(cov)):
            values[name] = float(value)
            estimates[name] = Estimate(float(value), SEAL_PARAMETERS[name],
                                       float(np.sqrt(max(var, 0.0))))
    for c, why in dropped.items():
        for side in ("pos", "neg"):
            for kind in ("static", "coulomb"):
                name = f"{kind}_gain_{side}_{c}"
                values[name] = 0.0
                estimates[name] = Estimate(0.0, SEAL_PARAMETERS[name], float("inf"),
                                           pinned=False, why=why)

    # stage 2: Coulomb forces, Stribeck constant and viscous coefficient from sliding
    v = np.concatenate([t.v for t in tests])
    gp = np.concatenate([t.gauge_p for t in tests])
    gn = np.concatenate([t.gauge_n for t in tests])
    f = np.concatenate([t.friction for t in tests])
    keep = np.abs(v) > SLIDING
    v, gp, gn, f = v[keep], gp[keep], gn[keep], f[keep]
    free = ([f"coulomb_force_{s}" for s in ("pos", "neg")]
            + [f"coulomb_gain_{s}_{c}" for s in ("pos", "neg") for c in chambers]
            + ["stribeck_constant", "viscous_friction"])
    scale = np.array([1.0 if "force" in n else 1e-5 if "gain" in n else 100.0 if
                      "stribeck" in n else 10.0 for n in free])

    def model_of(x):
        return SealFriction(**{**values, **dict(zip(free, x * scale))})

    def residual(x):
        return model_of(x).sliding(v, gp, gn) - f

    start = np.array([np.median(np.abs(f[v > 0])), np.median(np.abs(f[v < 0]))]
                     + [0.0] * (len(free) - 4) + [100.0, 0.0]) / scale
    lower = np.array([0.0, 0.0] + [-np.inf] * (len(free) - 4) + [0.0, 0.0])
    fit = least_squares(residual, start, bounds=(lower, np.inf), x_scale="jac")
    dof = max(v.size - len(free), 1)
    sigma2 = float(fit.fun @ fit.fun) / dof
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * sigma2
    correlate(free, cov)
    for name, x, var, s in zip(free, fit.x, np.diag(cov), scale):
        values[name] = float(x * s)
        estimates[name] = Estimate(float(x * s), SEAL_PARAMETERS[name],
                                   float(np.sqrt(max(var, 0.0)) * s))
    # a parameter nearly collinear with another cannot be told from it by these tests
    for i, a in enumerate(order):
        for j, b in enumerate(order):
            if i < j and abs(correlation[i, j]) > 0.95:
                for name, other in ((a, b), (b, a)):
                    e = estimates.get(name)
                    if e is not None and e.pinned:
                        estimates[name] = Estimate(e.value, e.unit, e.stderr, pinned=False,
                                                   why=f"correlated {correlation[i, j]:+.3f} "
                                                       f"with {other}")
    slowest = float(np.min(np.abs(v)))
    if values["stribeck_constant"] * slowest > 7.0:  # exp(-7) < 1e-3
        e = estimates["stribeck_constant"]
        estimates["stribeck_constant"] = Estimate(
            e.value, e.unit, e.stderr, pinned=False,
            why=f"the Stribeck decay (1/c = {1e3 / e.value:.3g} mm/s) ends below the slowest "
                f"sliding sample ({1e3 * slowest:.3g} mm/s): the tests do not see it")
    model = SealFriction(**values)
    static_resid = np.concatenate(res_static) if res_static else np.zeros(1)
    return FrictionFit(model=model, estimates={k: estimates[k] for k in SEAL_PARAMETERS},
                       rms_sliding=float(np.sqrt(np.mean(fit.fun ** 2))),
                       rms_breakaway=float(np.sqrt(np.mean(static_resid ** 2))),
                       breakaways=peaks, tests=tests, correlation=correlation)


def predicted_friction(samples: FrictionSamples, model: SealFriction) -> np.ndarray:
    """The model's friction force [N] at each sample of a test: sliding, the seal's curve
    at its velocity and pressures; at rest (slower than :data:`SLIDING`), the force that
    holds the carriage, which is the applied force up to the band's edge."""
    out = np.empty(samples.v.size)
    moving = np.abs(samples.v) > SLIDING
    out[moving] = model.sliding(samples.v[moving], samples.gauge_p[moving],
                                samples.gauge_n[moving])
    rest = ~moving
    out[rest] = np.clip(samples.friction[rest],
                        -model.static(-1, samples.gauge_p[rest], samples.gauge_n[rest]),
                        model.static(1, samples.gauge_p[rest], samples.gauge_n[rest]))
    return out


def median_sliding(samples: FrictionSamples, direction: int, model: SealFriction | None = None):
    """The median sliding friction [N, a magnitude] in ``direction`` of a test, measured
    or (with ``model``) predicted at the same samples."""
    pick = direction * samples.v > SLIDING
    if model is None:
        force = samples.friction[pick]
    else:
        force = model.sliding(samples.v[pick], samples.gauge_p[pick], samples.gauge_n[pick])
    return float(np.median(direction * force))


def leave_one_pressure_out(recordings, bench, *, pressure_dependent: bool = True) -> list[dict]:
    """For each test, fit on the others and predict its median sliding friction in each
    direction: ``{"test", "pressure" [Pa gauge], "direction", "measured", "predicted",
    "error"}`` (relative), one row a test and direction."""
    rows = []
    recordings = list(recordings)
    for i, held in enumerate(recordings):
        fit = fit_friction_tests(recordings[:i] + recordings[i + 1:], bench,
                                 pressure_dependent=pressure_dependent)
        samples = friction_samples(held, bench)
        for direction in (1, -1):
            measured = median_sliding(samples, direction)
            predicted = median_sliding(samples, direction, fit.model)
            rows.append({"test": held.name, "pressure": samples.pressure(),
                         "direction": direction, "measured": measured,
                         "predicted": predicted, "error": predicted / measured - 1.0})
    return rows


# --- LuGre --------------------------------------------------------------------------------

#: LuGre's parameters as fitted to friction tests, with units (the plug-in's names; its
#: sigma2 is the fitted viscous term, the bench's b already taken out)
LUGRE_PARAMETERS = {
    "static_force_pos": "N", "static_force_neg": "N", "coulomb_force_pos": "N",
    "coulomb_force_neg": "N", "stribeck_constant": "s/m", "viscous_friction": "N s/m",
    "bristle_stiffness": "N/m", "bristle_damping": "N s/m",
}


@kernel
def _lugre_forces(t, v, f_first, x, out):
    """LuGre's friction force at each sample of a test under its measured velocity v
    (held over each sample's step, where the bristle's equation is linear in z and
    integrates exactly); the bristle starts where it carries the first sample's force.
    x: F_s+, F_s-, F_c+, F_c-, c, sigma2, sigma0, sigma1."""
    fs_p, fs_n, fc_p, fc_n, c, s2, s0, s1 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    g0 = fs_p if f_first >= 0.0 else fs_n
    z = min(max(f_first, -g0), g0) / s0
    n = t.size
    for k in range(n):
        vk = v[k]
        if vk >= 0.0:
            g = fc_p + (fs_p - fc_p) * np.exp(-c * vk)
        else:
            g = fc_n + (fs_n - fc_n) * np.exp(c * vk)
        g = max(g, 1e-9)
        a = s0 * abs(vk) / g
        out[k] = s0 * z + s1 * (vk - a * z) + s2 * vk
        if k + 1 < n:
            h = t[k + 1] - t[k]
            if a * h > 1e-12:
                steady = vk / a
                z = steady + (z - steady) * np.exp(-a * h)
            else:
                z = z + vk * h


@dataclass(frozen=True)
class LuGreFit:
    """LuGre fitted to friction tests: its parameters (:data:`LUGRE_PARAMETERS`), their
    estimates, the tests and the RMS residuals over every sample and over the sliding
    ones."""

    values: dict[str, float]
    estimates: dict[str, Estimate]
    rms: float
    rms_sliding: float
    tests: list = field(repr=False)

    def predicted(self, samples: FrictionSamples) -> np.ndarray:
        """LuGre's friction force [N] at each sample of a test."""
        out = np.empty(samples.t.size)
        x = np.array([self.values[k] for k in LUGRE_PARAMETERS])
        _lugre_forces(np.ascontiguousarray(samples.t, dtype=float),
                      np.ascontiguousarray(samples.v, dtype=float), float(samples.friction[0]),
                      x, out)
        return out


def fit_lugre_tests(recordings, bench) -> LuGreFit:
    """Fit LuGre (the plug-in's form: ``g(v) = F_c + (F_s - F_c) exp(-c |v|)`` by
    direction, ``F = sigma0 z + sigma1 dz/dt + sigma2 v``) to friction tests on
    ``bench``: every sample of every test, the bristle's equation integrated under the
    measured velocity (:func:`_lugre_forces`), by nonlinear least squares from the stick
    model's fit (its sliding curve is LuGre's at constant speed); sigma0 and sigma1 in
    the logarithm. The forces do not depend on the pressures: LuGre has no pressure."""
    from scipy.optimize import least_squares

    stick = fit_friction_tests(recordings, bench, pressure_dependent=False)
    tests = stick.tests
    m = stick.model.as_dict()
    names = list(LUGRE_PARAMETERS)
    start = np.array([m["static_force_pos"], m["static_force_neg"], m["coulomb_force_pos"],
                      m["coulomb_force_neg"], m["stribeck_constant"], m["viscous_friction"],
                      math.log(1e5), math.log(100.0)])
    start[:4] = np.maximum(start[:4], 1e-3)
    data = [(np.ascontiguousarray(s.t, dtype=float), np.ascontiguousarray(s.v, dtype=float),
             float(s.friction[0]), np.asarray(s.friction, dtype=float)) for s in tests]
    buffers = [np.empty(d[0].size) for d in data]

    def physical(p):
        return np.concatenate([p[:6], np.exp(p[6:])])

    def residual(p):
        x = physical(p)
        parts = []
        for (t, v, f0, f), out in zip(data, buffers):
            _lugre_forces(t, v, f0, x, out)
            parts.append(out - f)
        return np.concatenate(parts)

    lower = np.array([1e-3, 1e-3, 1e-3, 1e-3, 0.0, 0.0, math.log(10.0), math.log(1e-3)])
    upper = np.array([np.inf, np.inf, np.inf, np.inf, 1e4, np.inf, math.log(1e10),
                      math.log(1e7)])
    fit = least_squares(residual, np.clip(start, lower + 1e-9, upper - 1e-9),
                        bounds=(lower, upper), x_scale="jac")
    x = physical(fit.x)
    dof = max(fit.fun.size - len(names), 1)
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * float(fit.fun @ fit.fun) / dof
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    estimates = {}
    for i, name in enumerate(names):
        se = float(sd[i] * x[i]) if i >= 6 else float(sd[i])  # d(exp p) = exp(p) dp
        estimates[name] = Estimate(float(x[i]), LUGRE_PARAMETERS[name], se)
    sliding = np.concatenate([np.abs(d[1]) > SLIDING for d in data])
    return LuGreFit(values=dict(zip(names, map(float, x))), estimates=estimates,
                    rms=float(np.sqrt(np.mean(fit.fun ** 2))),
                    rms_sliding=float(np.sqrt(np.mean(fit.fun[sliding] ** 2))), tests=tests)


def compare_friction_models(recordings, bench) -> dict:
    """The stick model (constant static and Coulomb forces), seal friction (the same,
    growing with the pressures) and LuGre (:func:`fit_lugre_tests`: a bristle, constant
    forces) on the same friction tests.

    For each: its fitted parameters' count, the RMS of the sliding residuals, Akaike's
    and Schwarz's criteria of the sliding fit (Gaussian residuals: ``n ln(RSS / n) + 2 k``
    and ``+ k ln n``), and, with three tests or more, the worst relative error of the
    median sliding friction predicted at each test's pressure from the others (leave one
    pressure out). A test's samples are correlated in time, so the criteria overstate
    the evidence; the held-out pressure is the honest test, and decides."""
    recordings = list(recordings)
    out: dict = {}
    for name, dependent in (("stick", False), ("seal", True)):
        fit = fit_friction_tests(recordings, bench, pressure_dependent=dependent)
        n = int(sum(np.count_nonzero(np.abs(t.v) > SLIDING) for t in fit.tests))
        k = sum(1 for e in fit.estimates.values() if np.isfinite(e.stderr))
        rss = max(n * fit.rms_sliding ** 2, 1e-300)
        row = {"parameters": k, "sliding_samples": n, "rms_sliding_n": fit.rms_sliding,
               "aic": float(n * np.log(rss / n) + 2 * k),
               "bic": float(n * np.log(rss / n) + k * np.log(n))}
        if len(recordings) >= 3:
            errors = [r["error"] for r in leave_one_pressure_out(
                recordings, bench, pressure_dependent=dependent)]
            row["held_out_worst_error"] = float(np.max(np.abs(errors)))
            row["held_out_median_error"] = float(np.median(np.abs(errors)))
        out[name] = row
    # LuGre, fitted over every sample (its bristle is the presliding); compared on the
    # same sliding samples
    lugre = fit_lugre_tests(recordings, bench)
    n = int(sum(np.count_nonzero(np.abs(t.v) > SLIDING) for t in lugre.tests))
    k = len(LUGRE_PARAMETERS)
    rss = max(n * lugre.rms_sliding ** 2, 1e-300)
    row = {"parameters": k, "sliding_samples": n, "rms_sliding_n": lugre.rms_sliding,
           "rms_all_n": lugre.rms, "aic": float(n * np.log(rss / n) + 2 * k),
           "bic": float(n * np.log(rss / n) + k * np.log(n)),
           "bristle_stiffness_n_per_m": lugre.values["bristle_stiffness"],
           "bristle_damping_n_s_per_m": lugre.values["bristle_damping"]}
    if len(recordings) >= 3:
        errors = []
        for i, held in enumerate(recordings):
            fit = fit_lugre_tests(recordings[:i] + recordings[i + 1:], bench)
            samples = friction_samples(held, bench)
            force = fit.predicted(samples)
            for direction in (1, -1):
                pick = direction * samples.v > SLIDING
                predicted = float(np.median(direction * force[pick]))
                errors.append(predicted / median_sliding(samples, direction) - 1.0)
        row["held_out_worst_error"] = float(np.max(np.abs(errors)))
        row["held_out_median_error"] = float(np.median(np.abs(errors)))
    out["lugre"] = row
    models = ("stick", "seal", "lugre")
    best_ic = min(models, key=lambda m: out[m]["aic"])
    decided = ("held_out_worst_error" in out["seal"])
    preferred = (min(models, key=lambda m: out[m]["held_out_worst_error"])
                 if decided else best_ic)
    out["preferred"] = preferred
    out["preferred_by"] = "the held-out pressures" if decided else "AIC (fewer than 3 tests)"
    out["preferred_by_aic"] = best_ic
    out["note"] = ("the samples of a test are correlated in time: AIC and BIC overstate "
                   "the evidence; the held-out pressure decides")
    return out
