"""
A controller of your own
========================

Any object with ``reset(measurement, reference)`` and ``step(t, measurement,
reference) -> (u_P, u_N)`` is a controller. Here a PD law with velocity feedforward,
written in Python, runs the paper's trajectory beside the built-in input/output
linearising law (Eq. 19), both with ideal sensors, and then under the paper's
switching supervisor.
"""

import matplotlib.pyplot as plt

import pneumadrive as pn


class PDFeedforward:
    """u = k_p e + k_d e' + k_ff v_d on both valves, in push-pull [V]."""

    def __init__(self, k_p=100.0, k_d=30.0, k_ff=15.0):
        self.k_p, self.k_d, self.k_ff = k_p, k_d, k_ff

    def reset(self, measurement, reference):
        pass

    def step(self, t, m, r):
        u = self.k_p * (r.y_d - m.y) + self.k_d * (r.v_d - m.v) + self.k_ff * r.v_d
        return u, -u


bench = pn.default_bench()
model = pn.identify(bench)
trajectory = pn.load_scenario("paper-fig9").trajectory
runs = {
    "PD + feedforward": PDFeedforward(),
    "PD + feedforward, switching": pn.SwitchingSupervisor(
        PDFeedforward(), bench=bench, model=model, eps1=1e-3),
    "linearising (Eq. 19)": pn.FeedbackLinearising(bench, model),
}
fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
for name, controller in runs.items():
    r = pn.simulate(bench, controller, trajectory=trajectory, sample_time=1e-3, substeps=1)
    m = pn.compute_metrics(r)
    print(f"{name:30s} max dynamic error {m['max_dynamic_error_m'] * 1e3:6.2f} mm, "
          f"mean static error {m['mean_static_error_m'] * 1e3:5.2f} mm, "
          f"{len(m['slip_events'])} slips")
    ax.plot(r.t, (r["y"] - r["y_d"]) * 1e3, lw=0.8, label=name)
ax.set(xlabel="t [s]", ylabel="y - y_d [mm]", ylim=(-15, 15),
       title="Tracking error: a Python law against the compiled one")
ax.legend()
plt.show()
