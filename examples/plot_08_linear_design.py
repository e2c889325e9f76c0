"""
A linear controller designed on the linearised drive
====================================================

``Drive.linearize`` gives the drive's linearisation at an operating point as a
python-control ``StateSpace``. Here: the carriage sliding at 50 mm/s in mid-stroke, an LQR
state feedback designed on it (the spools, 200 Hz, taken as instantaneous), then run on
the nonlinear drive tracking the same ramp from a 2 mm start error. The linear closed
loop predicts the nonlinear one as long as the carriage slides.
"""

import dataclasses

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import pneumadrive as pn

TS = 1e-3
bench = pn.default_bench()
drive = pn.Drive(bench, sample_time=TS)
op = drive.trim(velocity=0.05, position=-0.05)
lin = drive.linearize(op)
print(f"operating point: u = ({op.u[0]:.4f}, {op.u[1]:.4f}) V, p_P = {op.x[2]:.0f} Pa, "
      f"p_N = {op.x[3]:.0f} Pa")
print("poles [1/s]:", np.round(np.sort_complex(lin.poles()), 1))

# the reduced model (y, v, p_P, p_N): a spool at its static gain, x = u
i = {n: k for k, n in enumerate(lin.state_labels)}
mech = [i["y"], i["v"], i["p_P"], i["p_N"]]
A = lin.A[np.ix_(mech, mech)]
B = lin.A[np.ix_(mech, [i["x_P"], i["x_N"]])]
Q = np.diag([1 / 1e-4 ** 2, 1 / 0.02 ** 2, 1 / 2e4 ** 2, 1 / 2e4 ** 2])
R = np.diag([1.0, 1.0])
K, _, poles = ct.lqr(A, B, Q, R)
print("closed-loop poles of the reduced model [1/s]:", np.round(np.sort_complex(poles), 1))

# the linear closed loop (the full model, spools included), from a 2 mm start error
n = 400
t = np.arange(n + 1) * TS
full = ct.c2d(lin, TS, method="zoh")
dx0 = np.zeros(lin.nstates)
dx0[i["y"]] = -2e-3
x, y_lin = dx0.copy(), []
for _ in range(n + 1):
    y_lin.append(full.C @ x)
    du = -K @ (full.C @ x)
    x = full.A @ x + full.B @ du
y_lin = np.array(y_lin)

# the same controller on the nonlinear drive
start = op.initial_state()
d = pn.Drive(bench, sample_time=TS,
             initial=dataclasses.replace(start, position=start.position - 2e-3))
x_ref = op.x[[0, 1, 2, 3]].copy()
error = []
for k in range(n + 1):
    s = d.state
    ref = x_ref + np.array([op.velocity * k * TS, 0.0, 0.0, 0.0])
    dev = np.array([s["y"], s["v"], s["p_P"], s["p_N"]]) - ref
    error.append(dev)
    if k < n:
        du = -K @ dev
        d.step(op.u[0] + du[0], op.u[1] + du[1])
error = np.array(error)

fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax[0].plot(t, 1e3 * y_lin[:, 0], label="linear model")
ax[0].plot(t, 1e3 * error[:, 0], "--", label="nonlinear drive")
ax[0].set_ylabel("position error [mm]")
ax[0].legend()
ax[1].plot(t, 1e-5 * y_lin[:, 2], label="p_P, linear")
ax[1].plot(t, 1e-5 * error[:, 2], "--", label="p_P, nonlinear")
ax[1].plot(t, 1e-5 * y_lin[:, 3], label="p_N, linear")
ax[1].plot(t, 1e-5 * error[:, 3], "--", label="p_N, nonlinear")
ax[1].set_ylabel("pressure deviation [bar]")
ax[1].set_xlabel("t [s]")
ax[1].legend(ncol=2, fontsize=8)
fig.suptitle("LQR on the linearisation at 50 mm/s, run on the nonlinear drive")
fig.tight_layout()
print(f"largest difference of the position error, linear against nonlinear: "
      f"{1e3 * np.abs(y_lin[:, 0] - error[:, 0]).max():.3f} mm of 2 mm")
