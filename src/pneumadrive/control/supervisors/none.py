"""No supervisor: the position law acts at every sample."""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.plugins import PlugIn, register


@kernel
def no_decide(M, K, H, y, v, p_p, p_n, y_d, v_d):
    """Position control always: the mode stays as it started."""


NO_SUPERVISOR = register(PlugIn(role="supervisor", name="none", module=__name__,
                                kernels={"supervisor_decide": "no_decide"},
                                doc="position control only"))
