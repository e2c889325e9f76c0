"""The project's exceptions.

Every error caused by bad input is a :class:`ParameterError` (a ``ValueError``) whose
message names the field, the value and what is allowed, on one line.
"""


class ParameterError(ValueError):
    """A parameter, unit, file or option is invalid; the message says which and why."""


class SimulationError(RuntimeError):
    """A simulation could not continue (non-finite or non-physical state)."""

    def __init__(self, message: str, *, time: float, state: dict[str, float]):
        self.time = time
        self.state = state
        detail = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
        super().__init__(f"{message} at t = {time:.6f} s (state: {detail})")
