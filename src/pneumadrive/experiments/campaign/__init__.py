"""Campaigns: sweeps and Monte Carlo over any parameter and noise seed (:func:`sweep`).

The table comes back as a pandas DataFrame (the ``campaign`` extra: pandas, pyarrow);
``scheduler`` runs it on a Dask cluster (the ``dask`` extra: distributed).
"""

from pneumadrive.experiments.campaign.design import DESIGNS, parse_spec
from pneumadrive.experiments.campaign.runner import plan, summarise, sweep

__all__ = ["DESIGNS", "parse_spec", "plan", "summarise", "sweep"]
