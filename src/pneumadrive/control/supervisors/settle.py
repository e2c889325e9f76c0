"""The paper's open problem: no stick-slip without losing accuracy (issue 10, item 4).

The robust supervisor (:mod:`.robust`) holds the carriage where it stuck at the end of
the move, 0.1 to 0.3 mm from the target. Position control cannot do better: near the
target it stick-slips in jumps of about 0.27 mm, because it removes the force only
after the carriage has moved. This supervisor corrects the stuck error by small,
controlled knocks in pressure mode, then holds:

1. capture as the robust supervisor does (the force moved into [-hold_force,
   hold_force], default 0: the centre of any stiction band);
2. rest ``rest_time``, averaging the measured position; if its error to y_d exceeds
   ``tolerance``, knock (MODE_CORRECTING): ramp the force the model predicts towards the
   target at ``ramp`` N/s, and as soon as the measured position has moved ``detect``
   from where the knock began, put the force back to the centre (below any Coulomb
   friction: the carriage stops within milliseconds). Rest and measure again; at most
   ``max_knocks`` knocks, then hold (MODE_PRESSURE) with the brake of the robust
   supervisor;
3. in any phase, a measured position more than eps1 + brake_travel from y_d (a load or a
   pressure reading the model does not know has moved the held force off the band: the
   fault study, README) is braked by position control at once.

The size of a knock does not depend on the friction: the force ramps until the
carriage breaks away, whatever F_s is, and is removed as soon as it moves, so the
knock's travel is set by the detection and the pressure loop's speed. It needs no
friction value; the controller knows only the measurement and its model.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Slot
from pneumadrive.params import _q
from pneumadrive.plugins import PlugIn, register
from pneumadrive.control.base import MODE_CORRECTING, MODE_POSITION, MODE_PRESSURE, supervisor_record
from pneumadrive.control.supervisors.robust import RobustParams, RobustSwitching

# the sub-states while the pressures are regulated
_REST, _RAMP, _STOP, _DONE, _PRELOAD = 0, 1, 2, 3, 4


@kernel
def _references(M, H, force):
    """Both pressure references for the predicted force ``force``: the captured ones
    shifted by equal and opposite forces (their force-weighted sum kept)."""
    shift = 0.5 * (force - H.f_capture)
    H.p_p_d = min(max(H.p_p_capture + shift / M.area_p, M.p_low), M.p_high)
    H.p_n_d = min(max(H.p_n_capture - shift / M.area_n, M.p_low), M.p_high)
    H.f_target = force


@kernel
def _after_knock(K, H, travel, error_before):
    """Adapt the knock's peak force in its direction to the travel it gave: no motion,
    raise it; beyond the error (an overshoot), lower it; much short of it, raise a little."""
    if H.direction > 0.0:
        peak = H.peak_pos
    else:
        peak = H.peak_neg
    if travel < K.moved:
        # it did not move: a detection during the ramp was the noise, and the peak it
        # set there is no breakaway force; raise the peak the knock aimed at
        peak = H.peak_aimed + K.peak_step
    elif travel > 1.5 * abs(error_before):
        peak -= 0.5 * K.peak_step
    elif travel < 0.5 * abs(error_before):
        peak += 0.25 * K.peak_step
    peak = min(peak, K.force_limit)
    if H.direction > 0.0:
        H.peak_pos = peak
    else:
        H.peak_neg = peak


@kernel
def settle_decide(M, K, H, y, v, p_p, p_n, y_d, v_d):
    """The settling rule; H is updated in place."""
    if v_d != 0.0:
        if H.phase == _PRELOAD and H.mode == MODE_CORRECTING:
            H.count += 1
            moved = (y - H.y_stop) * H.direction > K.detect
            if moved or H.count >= K.preload_samples or abs(y - y_d) > K.eps1:
                H.mode = MODE_POSITION
                H.phase = _DONE
                H.still = 0
            return
        if K.preload > 0.0 and H.mode != MODE_POSITION and H.peak_pos > 0.0:
            # the move starts from a hold: preload the force towards it, a fraction of the
            # breakaway force the knocks have learnt, by the pressure loop; position
            # control takes over when the carriage moves or after preload_time
            H.direction = 1.0 if v_d > 0.0 else -1.0
            peak = H.peak_pos if H.direction > 0.0 else H.peak_neg
            _references(M, H, H.direction * K.preload * peak)
            H.phase = _PRELOAD
            H.mode = MODE_CORRECTING
            H.count = 0
            # (H.y_stop stays where the hold's last rest measured the carriage, a mean:
            # from one noisy sample, the noise would end the preload early)
            return
        H.mode = MODE_POSITION
        H.still = 0
        return
    if H.mode == MODE_POSITION:
        still = abs(y - y_d) <= K.eps1 and abs(v) <= K.eps2
        if still and H.still > 0 and abs(y - H.y_anchor) <= K.still_travel:
            H.still += 1
        elif still:
            H.still = 1
            H.y_anchor = y
        else:
            H.still = 0
        if H.still >= K.still_samples:
            H.mode = MODE_PRESSURE
            H.still = 0
            H.p_p_capture, H.p_n_capture = p_p, p_n
            H.f_capture = M.area_p * p_p - M.area_n * p_n - M.f_ext
            _references(M, H, min(max(H.f_capture, -K.hold_force), K.hold_force))
            H.phase = _REST
            H.count = 0
            H.y_sum = 0.0
            H.knocks = 0
            H.y_stop = y
            H.y_before = 0.0
            if H.peak_pos == 0.0:  # first stop: start the knocks low, learn upwards
                H.peak_pos = K.first_peak
                H.peak_neg = K.first_peak
        return
    if abs(y - y_d) > K.eps1 + K.brake_travel:
        # in any phase: the carriage has left the target's neighbourhood (a load or a
        # reading the model does not know moved the held force off the band), and
        # position control brakes it; it switches again after a new still window
        H.mode = MODE_POSITION
        H.still = 0
        return
    if H.phase == _REST:
        H.y_sum += y
        H.count += 1
        if H.count >= K.rest_samples:
            y_mean = H.y_sum / H.count
            error = y_mean - y_d
            if H.knocks > 0:
                _after_knock(K, H, abs(y_mean - H.y_stop), H.y_before)
            H.count = 0
            H.y_sum = 0.0
            H.y_stop = y_mean
            H.y_before = error
            if abs(error) > K.tolerance and H.knocks < K.max_knocks:
                H.phase = _RAMP
                H.mode = MODE_CORRECTING
                H.direction = -1.0 if error > 0.0 else 1.0
            else:
                H.phase = _DONE
                H.mode = MODE_PRESSURE
    elif H.phase == _RAMP:
        peak = H.peak_pos if H.direction > 0.0 else H.peak_neg
        moved = (y - H.y_stop) * H.direction > K.detect
        if moved or abs(H.f_target) >= peak:
            H.peak_aimed = peak
            if moved:  # it broke away below the peak: that is the peak to use
                if H.direction > 0.0:
                    H.peak_pos = abs(H.f_target)
                else:
                    H.peak_neg = abs(H.f_target)
            H.phase = _STOP
            H.count = 0
            H.knocks += 1
            _references(M, H, 0.0)  # the centre: below any Coulomb friction
        else:
            # fast to within slow_band of the peak, then slowly: the pressure loop lags
            # its reference by about 1/k, and the force it overshoots by breaks away
            near = abs(H.f_target) >= peak - K.slow_band
            step = K.ramp_step * (K.slow_fraction if near else 1.0)
            _references(M, H, H.f_target + H.direction * step)
    elif H.phase == _STOP:
        H.count += 1
        if H.count >= K.stop_samples:
            H.phase = _REST
            H.mode = MODE_PRESSURE
            H.count = 0
            H.y_sum = 0.0
    elif abs(y - H.y_stop) > K.brake_travel:
        H.mode = MODE_POSITION
        H.still = 0


SETTLE = register(PlugIn(
    role="supervisor", name="settle", module=__name__,
    kernels={"supervisor_decide": "settle_decide"},
    slots=(Slot("eps1", "m", "position threshold of the switch"),
           Slot("eps2", "m/s", "velocity threshold of the switch"),
           Slot("still_samples", "1", "samples the switch test must hold in a row"),
           Slot("still_travel", "m", "largest measured travel over the still window"),
           Slot("hold_force", "N", "largest |F| held at the capture"),
           Slot("brake_travel", "m", "travel from y_stop while held that brakes"),
           Slot("tolerance", "m", "static error below which no knock is made"),
           Slot("ramp_step", "N", "force ramp of a knock, per sample"),
           Slot("detect", "m", "measured travel that ends a knock's ramp"),
           Slot("rest_samples", "1", "samples averaged before deciding a knock"),
           Slot("stop_samples", "1", "samples after a knock before resting"),
           Slot("max_knocks", "1", "knocks at most per stop"),
           Slot("force_limit", "N", "largest |F| a knock ramps to"),
           Slot("first_peak", "N", "a knock's peak force at the first stop"),
           Slot("peak_step", "N", "step of the peak force when a knock did not move"),
           Slot("moved", "m", "travel below which a knock did not move"),
           Slot("slow_band", "N", "the ramp slows this far below the peak"),
           Slot("slow_fraction", "1", "the slow ramp, a fraction of the fast one"),
           Slot("preload", "1", "a move's preload, a fraction of the learnt breakaway force"),
           Slot("preload_samples", "1", "the preload's longest time", kind="i8")),
    memory=(Slot("still", "1", "samples in a row the switch test has held", kind="i8"),
            Slot("y_anchor", "m", "measured position where the still window began"),
            Slot("y_stop", "m", "the position held (the last rest's mean)"),
            Slot("phase", "1", "rest, ramp, stop or done", kind="i8"),
            Slot("count", "1", "samples in the phase", kind="i8"),
            Slot("y_sum", "m", "sum of the measured positions in a rest"),
            Slot("knocks", "1", "knocks made at this stop", kind="i8"),
            Slot("direction", "1", "sign of the knock"),
            Slot("y_before", "m", "the error before the knock"),
            Slot("peak_pos", "N", "the knock's peak force, learnt, towards +y"),
            Slot("peak_neg", "N", "the knock's peak force, learnt, towards -y"),
            Slot("peak_aimed", "N", "the peak the last knock aimed at"),
            Slot("f_target", "N", "the predicted force the references give"),
            Slot("f_capture", "N", "the predicted force at the capture"),
            Slot("p_p_capture", "Pa", "p_P at the capture"),
            Slot("p_n_capture", "Pa", "p_N at the capture")),
    doc="the stuck error corrected by controlled knocks, then a hold"))


@dataclass(frozen=True)
class SettleParams(RobustParams):
    """The settling supervisor's thresholds (RobustParams, then the knocks')."""

    tolerance: float = _q("m", 0.0, 1.0, lo_open=True, doc="static error left as it is",
                          default=25e-6)
    ramp: float = _q("N/s", 0.0, 1e7, lo_open=True, doc="force ramp of a knock",
                     default=8000.0)
    detect: float = _q("m", 0.0, 1.0, lo_open=True, doc="travel that ends a knock",
                       default=12e-6)
    rest_time: float = _q("s", 0.0, 10.0, lo_open=True, doc="averaging before a knock",
                          default=0.02)
    stop_time: float = _q("s", 0.0, 10.0, doc="wait after a knock", default=0.01)
    max_knocks: int = _q("1", 0, 1000, doc="knocks at most per stop", default=24)
    force_limit: float = _q("N", 0.0, 1e5, lo_open=True,
                            doc="largest |F| a knock ramps to", default=400.0)
    first_peak: float = _q("N", 0.0, 1e5, lo_open=True,
                           doc="a knock's peak force at the first stop", default=70.0)
    peak_step: float = _q("N", 0.0, 1e4, lo_open=True,
                          doc="step of the peak when a knock did not move", default=8.0)
    moved: float = _q("m", 0.0, 1.0, doc="travel below which a knock did not move",
                      default=4e-6)
    slow_band: float = _q("N", 0.0, 1e4, doc="the ramp slows this far below the peak",
                          default=20.0)
    slow_fraction: float = _q("1", 0.0, 1.0, lo_open=True,
                              doc="the slow ramp, a fraction of the fast one", default=0.1)
    preload: float = _q("1", 0.0, 1.5, doc="a move that starts from a hold first preloads "
                        "the force towards it, this fraction of the breakaway force the "
                        "knocks learnt (0: off)", default=0.0)
    preload_time: float = _q("s", 0.0, 1.0, doc="the preload's longest time",
                             default=0.05)

    def _check(self) -> None:
        super()._check()
        if not self.detect < self.brake_travel:
            raise ParameterError(f"controller.detect = {self.detect!r} m: must be < "
                                 f"brake_travel = {self.brake_travel:g} m")

    def record(self, sample_time: float):
        skip = {"still_time", "ramp", "rest_time", "stop_time", "preload_time"}
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        values.update(still_samples=max(1, round(self.still_time / sample_time)),
                      ramp_step=self.ramp * sample_time,
                      rest_samples=max(1, round(self.rest_time / sample_time)),
                      stop_samples=max(0, round(self.stop_time / sample_time)),
                      preload_samples=max(1, round(self.preload_time / sample_time)))
        return supervisor_record(SETTLE).pack(**values)


class SettleSwitching(RobustSwitching):
    """The settling supervisor (module doc) over a position law; keyword arguments are
    :class:`SettleParams`."""

    name = "settle"
    plugin = SETTLE
    params_class = SettleParams
