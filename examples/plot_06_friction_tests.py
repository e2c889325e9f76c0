"""
Seal friction fitted to real friction tests
===========================================

The friction tests shipped in ``tests/data/friction-tests/`` (CC0; their README says
where they come from) are a 25.7 mm cylinder moved by a test machine at four supply
pressures, once with an O-ring and once with an X-ring. ``pn.fit_friction_tests`` fits
seal friction, static and Coulomb forces growing linearly with the chamber's gauge
pressure, by direction; ``pn.leave_one_pressure_out`` fits on three pressures and
predicts the median sliding friction at the fourth.
"""

from pathlib import Path

import matplotlib.pyplot as plt

import pneumadrive as pn

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
data = next(p / "tests" / "data" / "friction-tests" for p in (here, *here.parents)
            if (p / "tests" / "data" / "friction-tests").is_dir())
rig = pn.Bench.from_toml(data / "rig.toml")

fig, axes = plt.subplots(1, 2, figsize=(11, 4), layout="constrained", sharey=True)
for ax, seal in zip(axes, ("O-ring", "X-ring")):
    tests = [pn.read_recording(p) for p in sorted(data.glob(f"{seal}*.csv"))]
    fit = pn.fit_friction_tests(tests, rig)
    f = fit.model
    print(f"{seal}: Coulomb force {f.coulomb_force_pos:.2f} N + "
          f"{f.coulomb_gain_pos_p * 1e5:.2f} N/bar moving +y, {f.coulomb_force_neg:.2f} N + "
          f"{f.coulomb_gain_neg_p * 1e5:.2f} N/bar moving -y")
    rows = pn.leave_one_pressure_out(tests, rig)
    for direction, marker in ((1, "o"), (-1, "s")):
        mine = [r for r in rows if r["direction"] == direction]
        p = [r["pressure"] / 1e5 for r in mine]
        ax.plot(p, [r["measured"] for r in mine], marker, color="k", mfc="none",
                label=f"measured, moving {'+' if direction > 0 else '-'}y")
        ax.plot(p, [r["predicted"] for r in mine], marker, color="C1",
                label="predicted from the other three")
        worst = max(abs(r["error"]) for r in mine)
        print(f"  moving {'+' if direction > 0 else '-'}y: worst error of a held-out "
              f"pressure {worst:.1%}")
    ax.set(title=seal, xlabel="gauge pressure [bar]")
axes[0].set_ylabel("median sliding friction [N]")
axes[0].legend(fontsize=8)
plt.show()
