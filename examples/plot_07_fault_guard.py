"""
A fault, and the guard that sees it
===================================

paper-fig10 with its position sensor stuck at 13 s, in the middle of the second move:
without the guard the controller drives the carriage into the end stop; with it, the
following error trips the guard, which centres both spools.
"""

import matplotlib.pyplot as plt

import pneumadrive as pn

base = pn.load_scenario("paper-fig10").replace(
    **{"faults.case": "position stuck", "faults.start": "13 s"})
fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
for guard in (False, True):
    exp = pn.run_scenario(base.replace(**{"guard.enabled": guard}))
    r = exp.result[12.5:16.0]
    ax.plot(r.t, r["y"] * 1e3, label=f"guard {'on' if guard else 'off'}")
    m = exp.metrics
    trip = m.get("guard_trip")
    print(f"guard {'on ' if guard else 'off'}: largest |y - y_d| after the fault "
          f"{m['max_error_after_fault_m'] * 1e3:.0f} mm, "
          f"{m['end_stop_impacts_after_fault']} end-stop impacts after the fault"
          + (f"; tripped at {trip['time_s']:.3f} s ({trip['reason']}), "
             f"{trip['travel_after_trip_m'] * 1e3:.1f} mm of travel after it" if trip else ""))
ax.plot(r.t, r["y_meas"] * 1e3, "k:", lw=0.8, label="the stuck reading")
ax.plot(r.t, r["y_d"] * 1e3, "k--", lw=0.8, label="reference")
ax.set(xlabel="t [s]", ylabel="y [mm]", title="Position sensor stuck at 13 s")
ax.legend()
plt.show()
