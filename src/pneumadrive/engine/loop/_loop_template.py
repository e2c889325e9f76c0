"""Template of the compiled closed loop for one plant module and one controller module.

Not imported as it is: :func:`pneumadrive.engine.loop.build.loop_module` writes a module of
this text with the marked block replaced by imports from the generated plant and
control modules; numba caches that module.
"""
# <plug-ins>
# </plug-ins>
from pneumadrive.jit.dispatcher import kernel
from pneumadrive.faults.guard import GUARD_MODE, guard_step, safe_plant
from pneumadrive.faults.kernels import stuck_commands
from pneumadrive.engine.loop.signals import CTL
from pneumadrive.plant.state import OK, Y, V
from pneumadrive.sensing.sensors import start_velocity_stage


@kernel(inline=True)
def record_control(ctl, k, ref, H, y, v, a, p_p, p_n):
    """Record the reference, the supervisor and the measurement at sample k."""
    ctl[CTL.y_d, k] = ref[0, k]
    ctl[CTL.v_d, k] = ref[1, k]
    ctl[CTL.a_d, k] = ref[2, k]
    ctl[CTL.ctrl_mode, k] = H.mode
    ctl[CTL.p_P_d, k] = H.p_p_d
    ctl[CTL.p_N_d, k] = H.p_n_d
    ctl[CTL.y_meas, k] = y
    ctl[CTL.v_meas, k] = v
    ctl[CTL.a_meas, k] = a
    ctl[CTL.p_P_meas, k] = p_p
    ctl[CTL.p_N_meas, k] = p_n


@kernel(nogil=True)  # a streamed run's writer thread formats while a chunk runs
def run_closed_loop(P, T, state, D, M, G, L, K, H, S, SM, noise, ref, sample_time, substeps,
                    out, ctl, ev_t, ev_kind, ev_count, k0, final, F, GD, GM):
    """Closed-loop run of a built-in controller (model M, law G and L, supervisor K and H)
    on the reference ref[:, k] = (y_d, v_d, a_d, j_d) at t = (k0 + k) Ts, measured by the
    chain S (memory SM, standard normals noise[:, k]), with the faults F and the guard GD
    (memory GM; :mod:`pneumadrive.faults`). Returns (status, samples done).

    F, GD and GM are None for a run without faults and guard: numba then compiles this
    function without their hooks (it prunes the branches on a None argument), a
    specialisation that a first run compiles in seconds less.

    A whole run is one call (k0 = 0, final): samples k = 0..n, n = ref.shape[1] - 1, the
    last one measured and recorded. A long run is cut into chunks that go on from each
    other's state: a chunk that is not ``final`` runs its ref.shape[1] samples and leaves
    the next sample to the next chunk (k0 its first sample's index)."""
    n = ref.shape[1] - 1 if final else ref.shape[1]
    x = _as_tuple(state)
    if k0 == 0:
        start_velocity_stage(S, SM, x[Y], x[V])
    status = OK
    k = 0
    u_p = 0.0
    u_n = 0.0
    acc = 0.0
    for k in range(n + 1 if final else n):
        kg = k0 + k
        t = kg * sample_time
        if F is not None:
            status, x = plant_faults(F, P, x, D, kg, t, ev_t, ev_kind, ev_count)
            if status != OK:
                break
        acc = acceleration(x, D, P)
        y, v, a, p_p, p_n = measure_plant(S, SM, noise, k, x, acc, F, kg, sample_time)
        u_p, u_n = control_step(M, G, L, K, H, y, v, a, p_p, p_n, ref[0, k], ref[1, k],
                                ref[2, k], ref[3, k])
        if GD is not None and GD.enabled:
            u_p, u_n = guard_step(GD, GM, kg, y, v, p_p, p_n, u_p, u_n, ref[0, k])
            if GM.tripped:  # the dump valve, the rod clamp
                safe_plant(GD, GM, P, kg)
        if F is not None:
            u_p, u_n = stuck_commands(F, kg, u_p, u_n)
        record_control(ctl, k, ref, H, y, v, a, p_p, p_n)
        if GM is not None and GM.tripped:
            ctl[CTL.ctrl_mode, k] = GUARD_MODE
        if k == n:
            break
        status, x = sample(P, T, S, SM, x, D, acc, k, t, u_p, u_n,
                           sample_time, substeps, out, ev_t, ev_kind, ev_count)
        if status != OK:
            break
    store(state, x)
    if status != OK:
        return status, k
    if final:
        record(out, n, x, D, acc, saturate(u_p, P.u_max), saturate(u_n, P.u_max), P)
    return OK, n
