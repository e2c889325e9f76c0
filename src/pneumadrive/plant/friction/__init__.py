"""Friction laws of the drive, one module each; importing this package registers them.

To add a friction law: a module here providing the ``friction`` role's kernels
(:data:`pneumadrive.plugins.ROLES`) and its :func:`~pneumadrive.plugins.register` call,
and its import below.
"""

from pneumadrive.plant.friction import lugre, seal, stick  # noqa: F401  (registers them)


def friction_plugin(bench):
    """The friction plug-in a bench names (``friction.model``)."""
    from pneumadrive.plugins import get

    return get("friction", bench.friction.model, field_name="friction.model")
