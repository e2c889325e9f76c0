"""Template of the compiled controller for one (law, supervisor) pair.

Not imported as it is: :func:`pneumadrive.engine.loop.build.control_module` writes a module of
this text with the marked block replaced by the imports of the chosen plug-ins'
kernels (``law_command``, ``supervisor_decide``), and numba caches that module.
"""
# <plug-ins>
# </plug-ins>
from pneumadrive.jit.dispatcher import kernel
from pneumadrive.control.base import MODE_PRESSURE
from pneumadrive.control.pressure import pressure_command


@kernel(inline=True)
def control_step(M, G, L, K, H, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """One sample of the controller: (u_P, u_N), saturated.

    M: the control model, G and L: the law's gains and memory, K and H: the supervisor's
    constants and memory (mode, pressure references), updated in place. The law is not
    called while the pressures are held, so its integrators freeze.
    """
    supervisor_decide(M, K, H, y, v, p_p, p_n, y_d, v_d)
    if H.mode >= MODE_PRESSURE:  # holding, or correcting by pressure references
        return pressure_command(M, K, y, v, p_p, p_n, H.p_p_d, H.p_n_d)
    u = law_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    lim = M.u_limit
    u = min(max(u, -lim), lim)
    return u, -u


@kernel
def controller_sample(Mc, Gc, Lc, Kc, Hc, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """:func:`control_step` callable from Python (the built-in laws' ``step``), with the
    records as one-element arrays (layout.cell), which numba types faster."""
    return control_step(Mc[0], Gc[0], Lc[0], Kc[0], Hc[0], y, v, a, p_p, p_n, y_d, v_d, a_d,
                        j_d)
