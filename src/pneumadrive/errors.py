"""The project's exceptions.

Every error caused by bad input is a :class:`ParameterError` (a ``ValueError``) whose
message names the field, the value and what is allowed, on one line.
"""


class ParameterError(ValueError):
    """A parameter, unit, file or option is invalid; the message says which and why."""


class ArgumentTypeError(ParameterError, TypeError):
    """An argument of the wrong type: a ParameterError and a TypeError both."""


def expect(value, cls: type | tuple[type, ...], name: str, what: str | None = None):
    """``value`` if it is a ``cls``; else an :class:`ArgumentTypeError` naming ``name``."""
    if not isinstance(value, cls):
        if what is None:
            names = cls if isinstance(cls, tuple) else (cls,)
            what = " or ".join(("a " if c.__name__[0] not in "AEIOU" else "an ") + c.__name__
                               for c in names)
        raise ArgumentTypeError(f"{name}: expected {what}, got {type(value).__name__}")
    return value


class SimulationError(RuntimeError):
    """A simulation could not continue (non-finite or non-physical state)."""

    def __init__(self, message: str, *, time: float, state: dict[str, float]):
        self.time = time
        self.state = state
        detail = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
        super().__init__(f"{message} at t = {time:.6f} s (state: {detail})")
