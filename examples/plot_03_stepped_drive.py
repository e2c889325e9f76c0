"""
The drive stepped from your own loop
====================================

``pn.Drive`` is the compiled plant and measurement chain, stepped one sample at a time
by a loop of your own. ``get_state`` and ``set_state`` branch a run: here a drive pushed
to 10 mm, then two futures from the same instant, one with the valves centred and one
pushing on.
"""

import matplotlib.pyplot as plt

import pneumadrive as pn

bench = pn.default_bench()
drive = pn.Drive(bench, sensors=pn.SensorChain(seed=3), samples=3000)
m = drive.reset()
for k in range(1000):
    u = 100.0 * (0.01 - m.y) - 30.0 * m.v
    m = drive.step(u, -u)
snapshot = drive.get_state()
print(f"at 1 s: y = {drive.state['y'] * 1e3:.3f} mm, {len(drive.events)} friction events")

futures = {}
for name, u in (("valves centred", 0.0), ("pushing on at 0.3 V", 0.3)):
    drive.set_state(snapshot)
    for k in range(1000):
        drive.step(u, -u)
    futures[name] = drive.result()

fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
for name, r in futures.items():
    ax.plot(r.t, r["y"] * 1e3, label=name)
    print(f"{name:20s} y at 2 s = {r['y'][-1] * 1e3:.3f} mm")
ax.axvline(1.0, color="k", lw=0.5)
ax.set(xlabel="t [s]", ylabel="y [mm]", title="Two futures of one drive, branched at 1 s")
ax.legend()
plt.show()
