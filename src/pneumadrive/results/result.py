"""The result of a simulation: named, unit-labelled time series, and the events."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Event:
    """A discrete event of the plant: ``kind`` at time ``t`` [s].

    Kinds: ``breakaway+`` / ``breakaway-`` (stick -> slip), ``stick`` (slip -> stick),
    ``reversal`` (the velocity changed sign without sticking), ``impact+`` / ``impact-``
    (an end stop was hit).
    """

    t: float
    kind: str


def _need(module: str, what: str):
    from importlib import import_module

    try:
        return import_module(module)
    except ImportError:
        extra = "campaign" if module.startswith("pyarrow") else "interop"
        raise ImportError(f"Result.{what}: needs {module} (pip install "
                          f"'pneumadrive[{extra}]')") from None


def _plain(value):
    """JSON for the NumPy scalars and arrays an info dict may hold."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON data")


#: rows formatted at a time: a long run never holds its whole table twice
CSV_BLOCK = 20_000


def csv_header(names, units) -> bytes:
    """The CSV file's first line: ``t [s]`` and ``name [unit]`` of each signal."""
    return (",".join(["t [s]"] + [f"{n} [{units[n]}]" for n in names]) + "\r\n").encode()


def csv_rows(columns, start: int, stop: int) -> bytes:
    """Rows start..stop-1 of the columns, each value '%.10g', formatted by compiled code
    (the bytes numpy.savetxt wrote)."""
    from pneumadrive.io.csvformat import format_rows

    rows = np.empty((stop - start, len(columns)))
    for j, c in enumerate(columns):
        rows[:, j] = c[start:stop]
    return format_rows(rows)


def bucket_extremes(y: np.ndarray, points: int) -> np.ndarray:
    """Indices of the lowest and the highest sample of y in each of about ``points``
    buckets of consecutive samples (each pair in time order), then the samples of the
    last, partial bucket: the samples a line needs to draw like the full one."""
    return extreme_indices(y, -(-y.size // points))


def extreme_indices(y: np.ndarray, size: int) -> np.ndarray:
    """:func:`bucket_extremes` with buckets of ``size`` samples (a run cut into chunks
    of a multiple of it gives, chunk by chunk, the whole run's buckets)."""
    n = y.size
    whole = n // size * size
    blocks = np.asarray(y)[:whole].reshape(-1, size)
    start = np.arange(blocks.shape[0]) * size  # a NaN counts as an extreme
    pairs = np.sort(np.stack([start + blocks.argmin(axis=1), start + blocks.argmax(axis=1)],
                             axis=1), axis=1).ravel()
    return np.concatenate([pairs, np.arange(whole, n)])


@dataclass(frozen=True, repr=False)
class Result:
    """Time series sampled at the controller's instants ``t`` [s], with their units.

    ``signals[name]`` has the shape of ``t``; ``units[name]`` is its unit. The friction
    ``mode`` is +1 (slipping, v > 0), 0 (stuck, v exactly 0) or -1 (slipping, v < 0).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[Event] = field(default_factory=list)
    sample_time: float = 1e-3
    info: dict = field(default_factory=dict)

    def __getitem__(self, name):
        """A signal by name, or (a slice of times [s]) the Result between two times."""
        if isinstance(name, slice):
            if name.step is not None:
                from pneumadrive.errors import ParameterError

                raise ParameterError("a time slice takes no step: result[t0:t1]")
            return self.between(name.start, name.stop)
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    def __repr__(self) -> str:
        names = list(self.signals)
        shown = ", ".join(names[:8]) + (f", ... ({len(names)})" if len(names) > 8 else "")
        duration = float(self.t[-1] - self.t[0]) if self.t.size else 0.0
        return (f"Result({duration:g} s at Ts = {1e3 * self.sample_time:g} ms, "
                f"{self.t.size} samples; signals: {shown}; {len(self.events)} events)")

    def between(self, t0: float | None = None, t1: float | None = None) -> "Result":
        """The samples with t0 <= t <= t1 [s] (either end open if None), and the events
        in that span."""
        from pneumadrive.errors import ParameterError

        def bound(value, name: str, default: float) -> float:
            if value is None:
                return default
            import numbers

            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{name} = {value!r}: a time slice takes times in s "
                                     "(numbers), e.g. result[26.0:40.0]")
            if np.isnan(value):
                raise ParameterError(f"{name} = nan: a time slice takes times in s")
            return float(value)

        lo = bound(t0, "t0", -np.inf)
        hi = bound(t1, "t1", np.inf)
        if not lo <= hi:
            raise ParameterError(f"between: t0 = {t0} s is after t1 = {t1} s")
        keep = (self.t >= lo) & (self.t <= hi)
        return Result(t=self.t[keep], signals={k: v[keep] for k, v in self.signals.items()},
                      units=dict(self.units), events=[e for e in self.events if lo <= e.t <= hi],
                      sample_time=self.sample_time, info=dict(self.info))

    def thinned(self, points: int = 1000, *, also: tuple[np.ndarray, ...] = ()) -> "Result":
        """A copy of at most about ``2 points`` samples a signal that draws like this one:
        in each of ``points`` buckets of consecutive samples, the samples where any signal
        (or any array of ``also``, e.g. an error y - y_d) has its lowest or its highest
        value, in time order. A figure of a long run is drawn from it: every spike and
        every extreme is kept. A Result of up to ``8 points`` samples is returned as is."""
        n = self.t.size
        if n <= 8 * points:
            return self
        keep = np.zeros(n, bool)
        for y in (*self.signals.values(), *also):
            keep[bucket_extremes(y, points)] = True
        keep[0] = keep[-1] = True
        idx = np.flatnonzero(keep)
        return Result(t=self.t[idx], signals={k: v[idx] for k, v in self.signals.items()},
                      units=dict(self.units), events=list(self.events),
                      sample_time=self.sample_time, info={**self.info, "thinned": True})

    # --- into the tools users already have (each imported when first called) ---

    def to_pandas(self):
        """A pandas DataFrame indexed by ``t [s]``, a column ``name [unit]`` a signal
        (the ``interop`` or ``campaign`` extra)."""
        pd = _need("pandas", "to_pandas")
        frame = pd.DataFrame({f"{n} [{self.units[n]}]": v for n, v in self.signals.items()},
                             index=pd.Index(self.t, name="t [s]"))
        frame.attrs["events"] = [(e.t, e.kind) for e in self.events]
        return frame

    def events_to_pandas(self):
        """The events as a DataFrame with columns ``t [s]`` and ``kind``."""
        pd = _need("pandas", "events_to_pandas")
        return pd.DataFrame({"t [s]": [e.t for e in self.events],
                             "kind": [e.kind for e in self.events]})

    def to_xarray(self):
        """An xarray Dataset over the coordinate t [s], each signal with its ``units``
        attribute; the events as the attributes ``event_times`` and ``event_kinds``."""
        xr = _need("xarray", "to_xarray")
        data = {n: ("t", v, {"units": self.units[n]}) for n, v in self.signals.items()}
        return xr.Dataset(data, coords={"t": ("t", self.t, {"units": "s"})},
                          attrs={"sample_time": self.sample_time,
                                 "event_times": [e.t for e in self.events],
                                 "event_kinds": [e.kind for e in self.events]})

    def to_control(self):
        """A python-control ``TimeResponseData``: the valve commands as its inputs, every
        other signal as an output, with their names (the ``interop`` extra)."""
        ct = _need("control", "to_control")
        inputs = [n for n in ("u_P", "u_N") if n in self.signals]
        outputs = [n for n in self.signals if n not in inputs]
        return ct.TimeResponseData(
            self.t, np.array([self.signals[n] for n in outputs]),
            inputs=np.array([self.signals[n] for n in inputs]) if inputs else None,
            output_labels=outputs, input_labels=inputs or None, sysname="pneumadrive",
            title="pneumadrive " + ("closed loop" if "y_d" in self.signals else "open loop"))

    def plot(self, **kwargs):
        """A figure of the run (returned, never shown): the experiment's panels for a
        closed loop, the drive's signals for an open loop."""
        from pneumadrive.results.plots import plot_experiment, plot_result

        if "y_d" in self.signals:
            return plot_experiment(self, **kwargs)
        return plot_result(self, **kwargs)

    def report(self, path: str | Path, *, metrics: dict | None = None,
               scenario: dict | None = None, title: str | None = None,
               overwrite: bool = False) -> Path:
        """Write the run's interactive HTML report to ``path`` (the ``report`` extra:
        plotly; :mod:`pneumadrive.results.interactive`); ``metrics`` and ``scenario``
        (``Experiment.metrics``, ``Scenario.to_dict()``) add the events, tables and
        stiction band they hold."""
        from pneumadrive.results.interactive import write_report

        return write_report(self, path, metrics=metrics, scenario=scenario, title=title,
                            overwrite=overwrite)

    @property
    def names(self) -> list[str]:
        return list(self.signals)

    def events_of(self, *kinds: str) -> list[Event]:
        """The events whose kind is one of ``kinds``."""
        return [e for e in self.events if e.kind in kinds]

    def to_csv(self, path: str | Path) -> Path:
        """Write ``t`` and every signal, one column each, headed ``name [unit]``."""
        path = Path(path)
        names = self.names
        import os
        from collections import deque
        from concurrent.futures import ThreadPoolExecutor

        columns = [self.t] + [self.signals[n] for n in names]
        n = self.t.size
        block = CSV_BLOCK

        def lines(i: int) -> bytes:
            return csv_rows(columns, i, min(i + block, n))

        with path.open("wb") as handle:
            handle.write(csv_header(names, self.units))
            starts = range(0, n, block)
            if len(starts) < 3 or (os.cpu_count() or 1) < 2:
                for i in starts:
                    handle.write(lines(i))
            else:  # two blocks formatted at once (the kernel releases the GIL), in order
                with ThreadPoolExecutor(2) as pool:
                    pending: deque = deque()
                    for i in starts:
                        pending.append(pool.submit(lines, i))
                        if len(pending) > 2:
                            handle.write(pending.popleft().result())
                    while pending:
                        handle.write(pending.popleft().result())
        return path

    def to_npz(self, path: str | Path) -> Path:
        """Write ``t``, every signal (its own array, float64, bitwise) and, as JSON, the
        units, events, sample time and info to one uncompressed ``.npz`` file: the binary
        form of the time series, 30 times faster to write than the CSV and exact."""
        import json

        path = Path(path)
        meta = {"units": self.units, "events": [[e.t, e.kind] for e in self.events],
                "sample_time": self.sample_time, "info": self.info,
                "signals": list(self.signals)}
        with path.open("wb") as handle:  # a handle: numpy would add .npz to the name
            np.savez(handle, t=self.t, meta=np.array(json.dumps(meta, default=_plain)),
                     **{f"signal_{i}": v for i, v in enumerate(self.signals.values())})
        return path

    @classmethod
    def from_npz(cls, path: str | Path) -> "Result":
        """The Result that :meth:`to_npz` wrote."""
        import json

        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {n: data[f"signal_{i}"] for i, n in enumerate(meta["signals"])}
            t = data["t"]
        return cls(t=t, signals=signals, units=meta["units"],
                   events=[Event(float(a), str(b)) for a, b in meta["events"]],
                   sample_time=float(meta["sample_time"]), info=meta["info"])

    def to_parquet(self, path: str | Path) -> Path:
        """Write ``t`` and every signal as Parquet columns (float64, each with its unit as
        field metadata), the events, sample time and info as the file's metadata (the
        ``campaign`` extra: pyarrow)."""
        import json

        pa = _need("pyarrow", "to_parquet")
        pq = _need("pyarrow.parquet", "to_parquet")
        fields = [pa.field("t", pa.float64(), metadata={"unit": "s"})] + [
            pa.field(n, pa.array(v[:0]).type, metadata={"unit": self.units[n]})
            for n, v in self.signals.items()]
        meta = {"events": [[e.t, e.kind] for e in self.events],
                "sample_time": self.sample_time, "info": self.info}
        table = pa.table([self.t, *self.signals.values()],
                         schema=pa.schema(fields, metadata={
                             "pneumadrive": json.dumps(meta, default=_plain)}))
        path = Path(path)
        pq.write_table(table, path)
        return path

    @classmethod
    def from_parquet(cls, path: str | Path) -> "Result":
        """The Result that :meth:`to_parquet` wrote."""
        import json

        pq = _need("pyarrow.parquet", "from_parquet")
        table = pq.read_table(Path(path))
        # the schema's (to_parquet), or the file's own key-value metadata (a streamed
        # run's, known only at its end)
        raw = (table.schema.metadata or {}).get(b"pneumadrive") or \
            (pq.read_metadata(Path(path)).metadata or {}).get(b"pneumadrive")
        if raw is None:
            from pneumadrive.errors import ParameterError

            raise ParameterError(f"{path}: not a pneumadrive time series (no 'pneumadrive' "
                                 "metadata)")
        meta = json.loads(raw)
        names = [n for n in table.column_names if n != "t"]
        units = {n: table.schema.field(n).metadata[b"unit"].decode() for n in names}
        return cls(t=table.column("t").to_numpy(),
                   signals={n: table.column(n).to_numpy() for n in names}, units=units,
                   events=[Event(float(a), str(b)) for a, b in meta["events"]],
                   sample_time=float(meta["sample_time"]), info=meta["info"])

    def events_to_csv(self, path: str | Path) -> Path:
        """Write the events as ``t [s],kind``."""
        path = Path(path)
        with path.open("w", newline="", encoding="utf-8") as handle:
            w = csv.writer(handle)
            w.writerow(["t [s]", "kind"])
            for e in self.events:
                w.writerow([f"{e.t:.12g}", e.kind])
        return path
