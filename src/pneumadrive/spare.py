"""Arrays that a run fills again once nobody else holds them.

A 40 s run fills 9.6 MB of signals and noise. Fresh from the allocator, that memory is
faulted in page by page as the loop first writes it: 3 to 4 ms of the loop's 20 on this
machine, where the same writes into memory already mapped take 0.4 ms. Runs in a loop
(a campaign, a sweep, a benchmark) drop each Result before the next run; its arrays can
then serve again. :class:`Spare` keeps the last array it handed out for a key and hands
it out again only if no one else holds a reference to it (a Result's signals are views
of it, and a view holds its base): otherwise it makes a new one. Nothing a caller still
holds is ever written.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np


class Spare:
    """The last array made for a key, reused when it is nobody else's (``keep`` keys)."""

    def __init__(self, keep: int = 1):
        self._arrays: dict = {}
        self._keep = keep

    def get(self, key, make: Callable[[], np.ndarray]) -> np.ndarray:
        """An array for ``key``: the spare one if only this pool held it, else make()."""
        a = self._arrays.pop(key, None)
        # popped, ``a`` is referenced by this frame alone unless something else (a
        # Result's view, another thread) holds it; what "alone" counts is measured on an
        # object held the same way, not assumed (interpreters count borrowed references
        # differently)
        probe = object()
        if a is None or sys.getrefcount(a) > sys.getrefcount(probe):
            a = make()
        self._arrays[key] = a
        while len(self._arrays) > self._keep:
            del self._arrays[next(iter(self._arrays))]
        return a
