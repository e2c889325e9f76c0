"""Experiments: scenarios described in TOML (:mod:`~pneumadrive.experiments.scenario`)
and campaigns over parameters and seeds (:mod:`~pneumadrive.experiments.campaign`)."""
