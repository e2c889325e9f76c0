"""
A campaign read with pandas
===========================

``pn.sweep`` returns a campaign's table as a pandas DataFrame, one row a run: here the
switching law's capture threshold ``eps1`` over 20 noise seeds of the bench's
measurement chain each, and what it does to the static error and the slips while the
pressures are held.
"""

import tempfile

import matplotlib.pyplot as plt

import pneumadrive as pn

out = tempfile.mkdtemp()
table = pn.sweep("paper-fig10", {"controller.eps1": "0.2 mm,0.3 mm,0.6 mm"}, seeds=20,
                 out=f"{out}/eps1")
ok = table[table["status"] == "ok"]
by = ok.groupby("controller.eps1")
print("mean static error, measured [mm], quartiles over the seeds:")
print((by["mean_static_error_measured_m"].quantile([0.25, 0.5, 0.75]) * 1e3).unstack())
print((by["slip_events_after_switch"].apply(lambda s: (s > 0).sum())).rename(
    "runs with a slip while held"))

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
groups = [g["mean_static_error_measured_m"] * 1e3 for _, g in by]
ax.boxplot(groups, tick_labels=[f"{v * 1e3:g} mm" for v in by.groups])
ax.set(xlabel="eps1", ylabel="mean static error, measured [mm]",
       title="paper-fig10 over 20 seeds a threshold")
plt.show()
