"""
The drive in a python-control interconnection
=============================================

``Drive.as_nlsys()`` is the drive as a python-control discrete-time ``nlsys``; it closes
a loop with any python-control system. Here a discrete PD controller written as an
``nlsys`` takes the carriage to 10 mm.
"""

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import pneumadrive as pn

plant = pn.Drive(pn.default_bench(), sample_time=1e-3, substeps=1).as_nlsys()


def pd(t, x, u, params):
    e = u[0] - u[1]
    return [100.0 * e - 30.0 * u[2], -(100.0 * e - 30.0 * u[2])]


ctrl = ct.nlsys(None, pd, inputs=["r", "y", "v"], outputs=["u_P", "u_N"], dt=1e-3,
                name="ctrl")
loop = ct.interconnect([plant, ctrl],
                       connections=[["drive.u_P", "ctrl.u_P"], ["drive.u_N", "ctrl.u_N"],
                                    ["ctrl.y", "drive.y"], ["ctrl.v", "drive.v"]],
                       inplist=["ctrl.r"], outlist=["drive.y"], inputs=["r"], outputs=["y"],
                       ignore_outputs=["drive.a", "drive.p_P", "drive.p_N"])
T = np.arange(1500) * 1e-3
resp = ct.input_output_response(loop, T, np.full(T.size, 0.01), X0=plant.x0)
print(f"y after 1.5 s: {resp.outputs[-1] * 1e3:.3f} mm")

fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
ax.plot(resp.time, resp.outputs * 1e3)
ax.set(xlabel="t [s]", ylabel="y [mm]", title="A python-control loop around the drive")
plt.show()
