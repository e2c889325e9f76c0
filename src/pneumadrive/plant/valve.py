"""The servodistributor ahead of its flow stage (MODEL.md section 2.1).

The spool's third-order dynamics (Eq. 1) are part of the plant's state; the valve
plug-in maps the spool position x [V] to the command the flow stage sees. The ideal
spool ("linear") passes it through: the flow stage opens from the first millivolt.
"""

from __future__ import annotations

from .._compile import kernel
from ..plugins import PlugIn, register


@kernel
def linear_command(x, P):
    """An ideal, zero-lapped spool: the flow stage sees the spool position itself."""
    return x


LINEAR = register(PlugIn(
    role="valve", name="linear", module=__name__, kernels={"valve_command": "linear_command"},
    pack=lambda bench: {}, doc="zero-lapped spool"))


def valve_plugin(bench) -> PlugIn:
    """The valve plug-in of a bench."""
    return LINEAR
