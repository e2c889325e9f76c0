"""Friction laws of the drive, one module each (see :mod:`pneumadrive.plugins`)."""


def friction_plugin(bench):
    """The friction plug-in a bench names (``friction.model``, default ``"stick"``)."""
    from ...plugins import get

    return get("friction", getattr(bench.friction, "model", "stick"), field_name="friction.model")
