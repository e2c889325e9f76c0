"""
FMUs co-simulated with fmpy
===========================

``pneumadrive export-fmu`` packs a scenario's drive (or its controller) as an FMI
co-simulation FMU. Here the drive of paper-fig10 is exported with ideal sensors, checked
with fmpy's validator, and driven open loop by fmpy's own ``simulate_fmu`` with a
push-pull sine on the valves. A pythonfmu FMU runs the host's Python: fmpy gets a
process of its own, as the FMU would in Simulink or OpenModelica.
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pneumadrive.cli import main

folder = Path(tempfile.mkdtemp())
fmu = folder / "drive.fmu"
main(["export-fmu", "drive", "paper-fig10", "--sensors", "ideal", "--out", str(fmu)])

master = f"""
import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
print("fmpy validate:", validate_fmu({str(fmu)!r}) or "no problem found")
t = np.arange(0.0, 4.001, 1e-3)
u = 1.5 * np.sin(2 * np.pi * 0.5 * t)
inputs = np.array(list(zip(t, u, -u)), dtype=[("time", float), ("u_P", float), ("u_N", float)])
r = simulate_fmu({str(fmu)!r}, stop_time=4.0, step_size=1e-3, output_interval=1e-3,
                 input=inputs, output=["y", "p_P", "p_N", "mode"])
np.savez({str(folder / "out.npz")!r}, **{{n: r[n] for n in r.dtype.names}})
"""
print(subprocess.run([sys.executable, "-c", master], capture_output=True, text=True,
                     check=True).stdout)
r = np.load(folder / "out.npz")
print(f"{r['time'].size} samples; y from {r['y'].min() * 1e3:.1f} to "
      f"{r['y'].max() * 1e3:.1f} mm; friction modes seen: {sorted(set(r['mode']))}")

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained")
ax1.plot(r["time"], r["y"] * 1e3)
ax1.set(ylabel="y [mm]", title="The drive FMU under fmpy, open loop")
ax2.plot(r["time"], r["p_P"] / 1e5, label="p_P")
ax2.plot(r["time"], r["p_N"] / 1e5, label="p_N")
ax2.set(xlabel="t [s]", ylabel="[bar]")
ax2.legend()
plt.show()
