"""Every packed structure of the compiled loop, declared once.

A structure is declared as a list of :class:`Slot` (name, unit, meaning). Everything the
code needs of it is derived from that declaration:

- :class:`Record`: constants and memories (the bench as the plant sees it, the control
  model, a law's gains, the sensor chain, a controller's or the chain's memory, the
  recorded signals). It is a NumPy structured type that numba compiles as a record:
  kernels read ``P.mass`` and ``mem.mode``, so that reading a slot of another structure
  is an attribute error at compile time, not a silent wrong number. Integer and boolean
  slots are typed as such (no float flags). :meth:`Record.pack` refuses a missing or an
  unknown slot.
- :class:`Table`: the recorded signals, one row of floats a signal and one column a
  sample, written by the kernels as ``out[SIG.y, k]`` (``SIG = table.index``, a named
  tuple of row numbers that numba folds into constants): each signal is then a
  contiguous row, handed to the Result without a copy or a transpose.
- :class:`TupleLayout`: the plant's continuous state, which travels through the kernels
  as a tuple of floats (numba keeps it in registers). Its index constants and its names
  (the state dict of a :class:`~pneumadrive.errors.SimulationError`) come from the
  declaration.
"""

from __future__ import annotations

import os
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

#: kernels run as plain Python (numba's NUMBA_DISABLE_JIT=1, read as numba reads it,
#: without importing numba): records are then np.record, whose slots read as attributes
#: (P.mass) the way the compiled kernels read them, so a breakpoint works in a kernel
_PLAIN_PYTHON = os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0")


@dataclass(frozen=True)
class Slot:
    """One slot of a packed structure: its name, unit, meaning, and NumPy kind.

    ``kind`` is ``"f8"`` (a float in ``unit``), ``"i8"`` (an integer) or ``"?"`` (a
    boolean); ``shape`` makes it a fixed-size array (e.g. a polynomial's coefficients).
    """

    name: str
    unit: str = "1"
    doc: str = ""
    kind: str = "f8"
    shape: tuple[int, ...] = ()


class _Declared:
    """Named slots, each declared once: their names and units."""

    def __init__(self, name: str, slots: tuple[Slot, ...]):
        names = [s.name for s in slots]
        if len(set(names)) != len(names):
            raise ValueError(f"{name}: a slot name is declared twice")
        self.name = name
        self.slots = tuple(slots)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    @property
    def units(self) -> dict[str, str]:
        return {s.name: s.unit for s in self.slots}


class Record(_Declared):
    """A structure of named slots, compiled by numba as a record (see the module doc)."""

    def __init__(self, name: str, slots: tuple[Slot, ...]):
        super().__init__(name, slots)
        self.dtype = np.dtype([(s.name, s.kind, s.shape) for s in slots], align=True)
        if _PLAIN_PYTHON:  # kernels run as Python: records read by attribute (np.record)
            self.dtype = np.dtype((np.record, self.dtype))

    def zeros(self) -> np.void:
        """A record with every slot zero (a memory before its reset)."""
        return np.zeros(1, dtype=self.dtype)[0]

    def copy(self, rec) -> np.void:
        """A fresh, writable record with the values of ``rec``."""
        return np.array([rec], dtype=self.dtype)[0]

    def array(self, n: int) -> np.ndarray:
        """An uninitialised array of n records (recorded signals, one record a sample)."""
        return np.empty(n, dtype=self.dtype)

    def pack(self, **values) -> np.void:
        """A record with every slot given: a missing or an unknown slot is refused."""
        missing = [n for n in self.names if n not in values]
        unknown = sorted(set(values) - set(self.names))
        if missing or unknown:
            raise TypeError(f"{self.name}: missing slots {missing}, unknown slots {unknown}")
        rec = self.zeros()
        for key, value in values.items():
            rec[key] = value
        return rec

    def as_dict(self, rec) -> dict:
        """The record's scalar slots as Python numbers (arrays as lists)."""
        return {n: rec[n].tolist() if np.ndim(rec[n]) else rec[n].item() for n in self.names}

    def __repr__(self) -> str:
        return f"Record({self.name!r}, {', '.join(self.names)})"


def fresh(rec: np.void) -> np.void:
    """A fresh, writable copy of a record (of any Record), backed by its own cell."""
    return np.array([rec], dtype=rec.dtype)[0]


def cell(rec: np.void) -> np.ndarray:
    """The one-element array that holds a record made by :class:`Record`.

    Kernels called from Python at every sample (the generic path) take their records
    this way: numba types an array argument in 0.3 us, a record in 1.9 us.
    """
    base = rec.base
    if not (isinstance(base, np.ndarray) and base.shape == (1,) and base.dtype == rec.dtype):
        raise TypeError("cell: the record was not made by Record.zeros, pack or copy")
    return base


class Table(_Declared):
    """Signals recorded sample by sample: a float array of shape (signals, samples)."""

    def __init__(self, name: str, slots: tuple[Slot, ...]):
        super().__init__(name, slots)
        if any(s.kind != "f8" or s.shape for s in slots):
            raise ValueError(f"{name}: a table records scalar floats only")
        # a named tuple of row numbers: kernels write out[index.y, k]
        self.index = namedtuple("_".join(name.split()) + "_rows", self.names)(
            *range(len(self.slots)))

    def empty(self, samples: int) -> np.ndarray:
        return np.empty((len(self.slots), samples))

    def columns(self, table: np.ndarray) -> dict[str, np.ndarray]:
        """Each signal of a recorded table, a contiguous row (a view, no copy)."""
        if table.ndim != 2 or table.shape[0] != len(self.slots) or not table.flags.c_contiguous:
            raise TypeError(f"{self.name}: expected a C-contiguous ({len(self.slots)}, n) table")
        return dict(zip(self.names, table))

    def __repr__(self) -> str:
        return f"Table({self.name!r}, {', '.join(self.names)})"


class TupleLayout:
    """A state that travels as a tuple of floats; slot i is ``slots[i]``."""

    def __init__(self, name: str, slots: tuple[Slot, ...]):
        self.name = name
        self.slots = tuple(slots)
        self.index = {s.name: i for i, s in enumerate(slots)}
        if len(self.index) != len(self.slots):
            raise ValueError(f"{name}: a slot name is declared twice")

    @property
    def size(self) -> int:
        return len(self.slots)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    def constants(self) -> range:
        """The index of every slot, in declaration order (to unpack into kernel constants)."""
        return range(len(self.slots))

    def as_dict(self, x) -> dict[str, float]:
        return {s.name: float(v) for s, v in zip(self.slots, x)}
