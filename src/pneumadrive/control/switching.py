"""The switching supervisor (section 3.2 of the paper), and the compiled dispatcher of
the built-in laws.

Position control while the trajectory moves; when v_d = 0, |y - y_stop| <= eps1 and
|v| <= eps2 all hold, switch to pressure regulation with the references captured at that
instant (p_P^d, p_N^d := p_P, p_N, then held); back to position control as soon as the
trajectory moves again (v_d != 0). At the start (at rest on a static trajectory) the
same test captures the rest pressures.

One addition to the paper: if the carriage drifts more than ``eps_back`` from y_stop
while its pressures are held (possible when the pressures were captured during a slip,
with a wide eps2: the held force then lies outside the stiction band), the supervisor
returns to position control instead of letting the carriage run to an end stop.
"""

from __future__ import annotations

from .._compile import kernel
from .base import EPS_1, EPS_2, EPS_BACK, LAW, LAW_NONE, MODE_POSITION, MODE_PRESSURE, SUPERVISED
from .position import position_command
from .pressure import pressure_command


@kernel(inline=True)
def supervise(C, mem, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """One sample of a built-in controller: (u_P, u_N).

    ``mem`` = [mode, p_P^d, p_N^d, the position law's integrator] is the controller's
    state, updated in place. The integrator is frozen while the pressures are held.
    """
    if C[SUPERVISED] > 0.5:
        if mem[0] == MODE_POSITION:
            if v_d == 0.0 and abs(y - y_d) <= C[EPS_1] and abs(v) <= C[EPS_2]:
                mem[0] = MODE_PRESSURE
                mem[1] = p_p
                mem[2] = p_n
        elif v_d != 0.0 or abs(y - y_d) > C[EPS_BACK]:
            mem[0] = MODE_POSITION
    elif int(C[LAW]) == LAW_NONE:
        mem[0] = MODE_PRESSURE
    if mem[0] == MODE_PRESSURE:
        return pressure_command(C, y, v, p_p, p_n, mem[1], mem[2])
    return position_command(C, mem, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
