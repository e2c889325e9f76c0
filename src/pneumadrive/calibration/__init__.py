"""Calibration: the model fitted to recordings of a drive of one's own.

- :mod:`~pneumadrive.calibration.recording`: recordings read and checked (a drive
  recording, or a friction test);
- :mod:`~pneumadrive.calibration.friction_tests`: the friction a test shows, and seal
  friction (pressure-dependent static and Coulomb forces) fitted to tests, with a
  leave-one-pressure-out check.
"""
