"""What a run gives: the :class:`~pneumadrive.results.result.Result`, its metrics
(:mod:`~pneumadrive.results.metrics`), figures (:mod:`~pneumadrive.results.plots`) and
text tables (:mod:`~pneumadrive.results.report`)."""
