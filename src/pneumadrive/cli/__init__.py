"""The ``pneumadrive`` command line (:mod:`~pneumadrive.cli.commands`) and the figures
it draws in a second process (:mod:`~pneumadrive.cli.figures`)."""

from pneumadrive.cli.commands import main

__all__ = ["main"]
