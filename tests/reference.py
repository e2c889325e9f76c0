"""An independent reference solution of the drive, for the tests and the benchmark.

The drive's equations (docs/MODEL.md section 2) written again in plain Python, from the
bench's parameters, and solved by SciPy's ``solve_ivp`` (DOP853) restarted at every
sample (zero-order hold) with terminal events for the friction and end-stop transitions.
It shares no code with the compiled plant; only the parameters are common.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


class ReferenceDrive:
    """The drive as a SciPy problem. State [y, v, p_P, p_N, x_P, x_P', x_P'', x_N, x_N', x_N'']."""

    def __init__(self, bench, p_p0, p_n0, t_p0=None, t_n0=None):
        c = bench.cylinder
        self.m = bench.load.mass
        self.sp = math.pi * c.bore**2 / 4
        self.sn = self.sp - math.pi * c.rod_diameter**2 / 4
        self.half = c.stroke / 2
        self.vdp, self.vdn = c.dead_volume_p, c.dead_volume_n
        self.b = bench.load.viscous_friction
        self.fext = bench.supply.atmospheric_pressure * (self.sp - self.sn) + bench.load.external_load
        f = bench.friction
        self.fs = {1: f.static_force_pos, -1: f.static_force_neg}
        self.fc = {1: f.coulomb_force_pos, -1: f.coulomb_force_neg}
        self.cs = f.stribeck_constant
        self.e = bench.end_stops.restitution
        self.k = bench.air.polytropic_index
        self.r = bench.air.gas_constant
        s = bench.supply
        self.ps, self.pe, self.ts = s.supply_pressure, s.exhaust_pressure, s.supply_temperature
        w = 2 * math.pi * bench.valve.bandwidth
        z = bench.valve.damping
        # (s + w)(s^2 + 2 z w s + w^2) expanded
        self.a = (w + 2 * z * w, 2 * z * w * w + w * w, w**3)
        self.umax = bench.valve.command_limit
        fl = bench.flow
        self.cmax, self.cleak = fl.max_conductance, fl.leak_fraction * fl.max_conductance
        self.bcr, self.lam = fl.critical_ratio, fl.laminar_ratio
        self.rho0, self.t0 = fl.reference_density, fl.reference_temperature
        self.pp0, self.pn0 = p_p0, p_n0
        self.tp0 = self.ts if t_p0 is None else t_p0
        self.tn0 = self.ts if t_n0 is None else t_n0

    # --- physics -------------------------------------------------------------------
    def phi(self, ratio):
        if ratio <= self.bcr:
            return 1.0
        edge = 1.0 - self.lam
        if ratio >= edge:
            at_edge = math.sqrt(1.0 - ((edge - self.bcr) / (1.0 - self.bcr)) ** 2)
            return at_edge * (1.0 - ratio) / self.lam
        return math.sqrt(1.0 - ((ratio - self.bcr) / (1.0 - self.bcr)) ** 2)

    def q_iso(self, cond, p_up, t_up, p_dn, t_dn):
        if p_dn > p_up:
            return -self.q_iso(cond, p_dn, t_dn, p_up, t_up)
        return cond * self.rho0 * p_up * math.sqrt(self.t0 / t_up) * self.phi(p_dn / p_up)

    def q_valve(self, u, p, temp):
        frac = u / self.umax
        c_in = self.cleak + (self.cmax - self.cleak) * min(1.0, max(0.0, frac))
        c_out = self.cleak + (self.cmax - self.cleak) * min(1.0, max(0.0, -frac))
        return self.q_iso(c_in, self.ps, self.ts, p, temp) - self.q_iso(c_out, p, temp, self.pe, self.ts)

    def temperatures(self, p_p, p_n):
        n = 1.0 - 1.0 / self.k
        return self.tp0 * (p_p / self.pp0) ** n, self.tn0 * (p_n / self.pn0) ** n

    def applied(self, z):
        return self.sp * z[2] - self.sn * z[3] - self.fext

    def rhs(self, t, z, mode, u_p, u_n):
        y, v, p_p, p_n = z[0], z[1], z[2], z[3]
        t_p, t_n = self.temperatures(p_p, p_n)
        v_p = self.vdp + self.sp * (self.half + y)
        v_n = self.vdn + self.sn * (self.half - y)
        dz = np.empty(10)
        dz[2] = self.k * (self.r * t_p * self.q_valve(z[4], p_p, t_p) - self.sp * p_p * v) / v_p
        dz[3] = self.k * (self.r * t_n * self.q_valve(z[7], p_n, t_n) + self.sn * p_n * v) / v_n
        if mode == 0:
            dz[0] = dz[1] = 0.0
        else:
            dry = mode * (self.fc[mode] + (self.fs[mode] - self.fc[mode]) * math.exp(-self.cs * abs(v)))
            dz[0] = v
            dz[1] = (self.applied(z) - self.b * v - dry) / self.m
        a11, a12, a13 = self.a
        for i, u in ((4, u_p), (7, u_n)):
            dz[i] = z[i + 1]
            dz[i + 1] = z[i + 2]
            dz[i + 2] = a13 * (u - z[i]) - a12 * z[i + 1] - a11 * z[i + 2]
        return dz

    # --- hybrid solution ------------------------------------------------------------
    def events(self, mode, stop):
        if mode != 0:
            def motion_stops(t, z, *a):
                return mode * z[1]

            def stop_reached(t, z, *a):
                return self.half - mode * z[0]
            funcs = [motion_stops, stop_reached]
        else:
            funcs = []
            if stop != 1:
                funcs.append(lambda t, z, *a: self.fs[1] - self.applied(z))
            if stop != -1:
                funcs.append(lambda t, z, *a: self.applied(z) + self.fs[-1])
        for f in funcs:
            f.terminal = True
            f.direction = -1
        return funcs

    def at_rest(self, force, blocked):
        if force > self.fs[1] and blocked != 1:
            return 1
        if force < -self.fs[-1] and blocked != -1:
            return -1
        return 0

    def run(self, commands, sample_time, y0=0.0, rtol=1e-11):
        """Solve over len(commands) samples; returns (states at the samples, event list)."""
        z = np.zeros(10)
        z[0], z[2], z[3] = y0, self.pp0, self.pn0
        stop = 0
        mode = self.at_rest(self.applied(z), 0)
        atol = np.array([1e-13, 1e-13, 1e-6, 1e-6, 1e-11, 1e-8, 1e-5, 1e-11, 1e-8, 1e-5])
        out = [z.copy()]
        events = []
        for k, (u_p, u_n) in enumerate(commands):
            u_p = min(max(u_p, -self.umax), self.umax)
            u_n = min(max(u_n, -self.umax), self.umax)
            t, t_end = k * sample_time, (k + 1) * sample_time
            while t < t_end:
                evs = self.events(mode, stop)
                sol = solve_ivp(self.rhs, (t, t_end), z, method="DOP853", rtol=rtol, atol=atol,
                                events=evs, args=(mode, u_p, u_n))
                z = sol.y[:, -1].copy()
                if sol.status != 1:
                    break
                t = sol.t[-1]
                # which event fired
                fired = [i for i, te in enumerate(sol.t_events) if len(te)][0]
                kind, mode, stop, z = self.transition(mode, stop, evs, fired, z)
                events.append((t, kind))
            out.append(z.copy())
        return np.array(out), events

    def transition(self, mode, stop, evs, fired, z):
        if mode == 0:
            up = (stop != 1) and fired == 0
            return ("breakaway+", 1, 0, z) if up else ("breakaway-", -1, 0, z)
        if fired == 0:
            z[1] = 0.0
            new = self.at_rest(self.applied(z), stop)
            kind = "stick" if new == 0 else ("reversal" if new != mode else
                                             ("breakaway+" if new > 0 else "breakaway-"))
            return kind, new, stop, z
        z[0] = mode * self.half
        kind = "impact+" if mode > 0 else "impact-"
        if self.e * abs(z[1]) > 1e-6:
            z[1] = -self.e * z[1]
            return kind, -mode, 0, z
        z[1] = 0.0
        return kind, self.at_rest(self.applied(z), mode), mode, z
