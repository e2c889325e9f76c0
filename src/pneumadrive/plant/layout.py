"""Layout of the packed arrays shared by the compiled kernels.

The plant's continuous state ``x`` (float64, length :data:`NX`)::

    Y, V        carriage position [m] and velocity [m/s]
    PP, PN      chamber pressures [Pa] (absolute)
    XP..XP2     spool position of valve P [V] and its first two derivatives
    XN..XN2     the same for valve N
    TH_P, TH_N  theta_X = (p_X / p_X0)^((k - 1) / (2 k)) [1]: the polytropic law
                T_X = T_X0 theta_X^2 in differential form, integrated with the pressures
                (it saves the power function in every evaluation of the rates)

The discrete state is two integers: the friction mode (+1 slip with v > 0, 0 stick,
-1 slip with v < 0) and the end-stop contact (+1 at y = +l/2, -1 at y = -l/2, 0 free).

The parameter vector ``P`` (float64, length :data:`NP`) holds the bench in SI units,
packed once per simulation by :func:`pneumadrive.plant.drive.pack`.
"""

Y, V, PP, PN, XP, XP1, XP2, XN, XN1, XN2, TH_P, TH_N = range(12)
NX = 12

(
    MASS, AREA_P, AREA_N, VDEAD_P, VDEAD_N, HALF_STROKE, VISCOUS, F_EXT,
    FS_POS, FS_NEG, FC_POS, FC_NEG, STRIBECK, RESTITUTION,
    KAPPA, GAS_R, P_SUPPLY, P_EXHAUST,
    A11, A12, A13, U_MAX,
    C_MAX, C_LEAK, B_CR, RHO_0, FLOW_TABLE,
    T_REF_P, T_REF_N, T_EXP, ROOT_SUPPLY, ROOT_REF_P, ROOT_REF_N,
    INV_SPAN, R_EDGE, LAM_SLOPE, INV_U_MAX, INV_MASS,
) = range(38)
NP = 38

# friction modes
SLIP_POS, STICK, SLIP_NEG = 1, 0, -1

# event kinds recorded by the kernel
EV_BREAKAWAY_POS, EV_BREAKAWAY_NEG, EV_STICK, EV_REVERSAL, EV_IMPACT_POS, EV_IMPACT_NEG = (
    1, 2, 3, 4, 5, 6)
EVENT_NAMES = {
    EV_BREAKAWAY_POS: "breakaway+",
    EV_BREAKAWAY_NEG: "breakaway-",
    EV_STICK: "stick",
    EV_REVERSAL: "reversal",
    EV_IMPACT_POS: "impact+",
    EV_IMPACT_NEG: "impact-",
}

# kernel status codes
OK, NON_FINITE, NON_POSITIVE_PRESSURE, TOO_MANY_EVENTS, EVENT_BUFFER_FULL = range(5)
