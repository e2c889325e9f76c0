"""The ``pneumadrive`` command line (:mod:`~pneumadrive.cli.commands`) and the figures
it draws in a second process (:mod:`~pneumadrive.cli.figures`).

``main`` is loaded when first used, so that the drawing process, which imports
``pneumadrive.cli.figures``, does not import the command line and what it runs.
"""

__all__ = ["main"]


def __getattr__(name: str):
    if name == "main":
        from pneumadrive.cli.commands import main

        return main
    raise AttributeError(f"module 'pneumadrive.cli' has no attribute {name!r}")
