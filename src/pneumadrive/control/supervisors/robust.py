"""A switching supervisor that cannot run away (issue 10): the paper's switch, made sure.

The paper's supervisor captures the pressures at the first sample where v_d = 0,
|y - y_d| <= eps1 and |v| <= eps2. Two things go wrong on a bench (measured over 200
noise seeds, README): the carriage may have broken away just before that sample (the
measured velocity lags, so |v| <= eps2 still holds) and the captured pressures then hold
a force outside the stiction band; or a force captured close to the band's edge is
crossed later by the pressure loop's small errors. With no position feedback, the
carriage then runs until eps_back.

This supervisor changes three things, using only the measurement and the control model
(the bench's areas and external force; never the plant's friction):

1. **Switch when the carriage is stuck**: the paper's test, over a window of
   ``still_time`` in which the measured position stays within ``still_travel`` of
   where it began. Measured over 800 runs (README): a window does not help, it hurts;
   while it waits, position control keeps ramping the force, and a carriage stuck near
   the band's edge breaks away inside the window (20 ms: 6 runs of 800 slipped while
   held; one sample: none). So the default is one sample, and the robust scenario takes
   eps1 wide enough (0.6 mm) that the carriage, stuck at the end of the move with its
   lag, switches at the stop, before position control makes it slip.
2. **Hold a force inside the band the controller assumes**: at the switch the force the
   model predicts from the measured pressures, F = S_P p_P - S_N p_N - F_ext, is moved
   into [-hold_force, hold_force] (the stiction band the controller assumes, less its
   margin) by shifting both references in opposite directions by equal forces (their
   sum, the drive's stiffness, kept). A force already inside is left as captured. The
   pressure loop moves F there monotonically (both errors decay as exp(-k t)), so it
   never leaves [min(F, F*), max(F, F*)] on the way.
3. **Brake at once**: if the measured position leaves y_stop by more than
   ``brake_travel`` while held, back to position control (whose feedback stops the
   carriage), and switch again only after a new still window.

The paper's own supervisor (:mod:`.paper`) stays as published.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Slot
from pneumadrive.params import _q
from pneumadrive.plugins import PlugIn, register
from pneumadrive.control.base import MODE_POSITION, MODE_PRESSURE, supervisor_record
from pneumadrive.control.supervisors.paper import SwitchingSupervisor, SwitchTest


@kernel
def robust_decide(M, K, H, y, v, p_p, p_n, y_d, v_d):
    """The robust switching rule; H is updated in place."""
    if H.mode == MODE_POSITION:
        still = v_d == 0.0 and abs(y - y_d) <= K.eps1 and abs(v) <= K.eps2
        if still and H.still > 0 and abs(y - H.y_anchor) <= K.still_travel:
            H.still += 1
        elif still:
            H.still = 1
            H.y_anchor = y
        else:
            H.still = 0
        if H.still >= K.still_samples:
            H.mode = MODE_PRESSURE
            H.y_stop = y
            H.still = 0
            # the force the model predicts, moved into [-hold_force, hold_force] by equal
            # and opposite forces on both chambers
            force = M.area_p * p_p - M.area_n * p_n - M.f_ext
            target = min(max(force, -K.hold_force), K.hold_force)
            shift = 0.5 * (target - force)
            H.p_p_d = min(max(p_p + shift / M.area_p, M.p_low), M.p_high)
            H.p_n_d = min(max(p_n - shift / M.area_n, M.p_low), M.p_high)
    elif v_d != 0.0 or abs(y - H.y_stop) > K.brake_travel:
        H.mode = MODE_POSITION
        H.still = 0


ROBUST = register(PlugIn(
    role="supervisor", name="robust", module=__name__,
    kernels={"supervisor_decide": "robust_decide"},
    slots=(Slot("eps1", "m", "position threshold of the switch"),
           Slot("eps2", "m/s", "velocity threshold of the switch"),
           Slot("still_samples", "1", "samples the switch test must hold in a row"),
           Slot("still_travel", "m", "largest measured travel over the still window"),
           Slot("hold_force", "N", "largest |F| held: the assumed band less its margin"),
           Slot("brake_travel", "m", "travel from y_stop while held that brakes")),
    memory=(Slot("still", "1", "samples in a row the switch test has held", kind="i8"),
            Slot("y_anchor", "m", "measured position where the still window began"),
            Slot("y_stop", "m", "measured position at the switch")),
    doc="the paper's switch made sure: stuck over a window, a held force inside an "
        "assumed band, a brake"))


@dataclass(frozen=True)
class RobustParams(SwitchTest):
    """The robust supervisor's gains and thresholds (tuning values of the controller)."""

    still_time: float = _q("s", 0.0, 10.0, doc="the switch test holds that long in a row",
                           default=0.001)
    still_travel: float = _q("m", 0.0, 1.0, lo_open=True,
                             doc="measured travel allowed over the still window",
                             default=20e-6)
    hold_force: float = _q("N", 0.0, 1e5, doc="largest |F| the held pressures give "
                           "(the stiction band assumed, less a margin)", default=40.0)
    brake_travel: float = _q("m", 0.0, 1.0, lo_open=True,
                             doc="travel from y_stop while held that brakes",
                             default=0.1e-3)

    def _check(self) -> None:
        if not self.brake_travel > self.still_travel:
            raise ParameterError(f"controller.brake_travel = {self.brake_travel!r} m: must be "
                                 f"> still_travel = {self.still_travel:g} m")

    def record(self, sample_time: float):
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "still_time"}
        values["still_samples"] = max(1, round(self.still_time / sample_time))
        return supervisor_record(ROBUST).pack(**values)


class RobustSwitching(SwitchingSupervisor):
    """The robust switching supervisor (module doc) over a position law.

    Keyword arguments are :class:`RobustParams`: k_p, k_n [1/s], eps1 [m], eps2 [m/s],
    still_time [s], still_travel [m], hold_force [N], brake_travel [m]. The still window
    is counted in samples of the law's sample time (``sample_time``, default 1 ms, for
    a controller that is not built in).
    """

    name = "robust"
    plugin = ROBUST
    params_class = RobustParams

    def __init__(self, position, *, bench=None, model=None, sample_time: float = 1e-3,
                 **params):
        if not (isinstance(sample_time, (int, float)) and 0 < sample_time <= 0.1):
            raise ParameterError(f"sample_time = {sample_time!r} s: allowed range (0, 0.1] s")
        self._window_ts = float(sample_time)
        super().__init__(position, bench=bench, model=model, **params)

    def _constants(self):
        return self.params.record(self._window_ts)

    def _own_sample_time(self):
        return self._window_ts  # the still window is counted in samples of it
