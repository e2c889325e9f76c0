"""A long run streamed: its time series written to disk chunk by chunk as it is computed,
in flat memory.

A run of more samples than a chunk (``simulate._CHUNK``) goes chunk by chunk anyway
(its reference and noise one chunk at a time); with a :class:`Stream` each chunk's
signals are also written to the CSV file at once and then dropped. What is kept:

- the signals the metrics read (:data:`METRIC_SIGNALS`), at full rate: the Result of a
  streamed run holds only those, and its metrics are those of the full run;
- the figure's copy: in buckets of consecutive samples, the samples where any signal (or
  y - y_d, y_meas - y_d) is lowest or highest, exactly what :meth:`Result.thinned` keeps
  of the whole run (chunks are cut on bucket boundaries), so the figure is the same.

The CSV file has the same bytes as :meth:`Result.to_csv` of the whole run; an ``npz`` file
(each signal appended to its own ``.npy`` as it comes, zipped at the end) and a Parquet
file (a row group a chunk) read back, with :meth:`Result.from_npz` and
:meth:`Result.from_parquet`, as the whole run's :meth:`Result.to_npz` and
:meth:`Result.to_parquet` do, bit for bit. A 4000 s run
of paper-fig10 at full rate then holds t and 10 signals of 4 million samples instead of
t and 26 (0.35 GB instead of 0.86; its peak: 0.60 GB instead of 1.25).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pneumadrive.results.result import CSV_BLOCK, Result, csv_header, csv_rows, extreme_indices

#: what compute_metrics reads (besides t and the events)
METRIC_SIGNALS = ("y", "v", "p_P", "p_N", "F_a", "y_d", "v_d", "ctrl_mode", "y_meas",
                  "v_meas")
#: the figure's buckets (Figures.experiment thins to this many)
FIGURE_POINTS = 2000


class Stream:
    """The consumer of a streamed run's chunks (see the module doc).

    ``samples`` is the run's number of samples (n + 1); ``csv`` the file the series goes
    to (None: none written)."""

    def __init__(self, samples: int, csv: str | Path | None = None, *,
                 npz: str | Path | None = None, parquet: str | Path | None = None,
                 points: int = FIGURE_POINTS):
        self.samples = int(samples)
        self.points = points
        #: bucket size of Result.thinned(points) over the whole run; chunks are multiples
        self.bucket = -(-self.samples // points)
        self.csv = None if csv is None else Path(csv)
        self.npz = None if npz is None else Path(npz)
        self.parquet = None if parquet is None else Path(parquet)
        self._npy: list = []          # the npz's members being written, t first
        self._pq = None               # the Parquet writer
        self._handle = None
        self._writer = None
        self._pending = None
        self.kept: dict[str, np.ndarray] = {}
        self.units: dict[str, str] = {}
        self._names: list[str] | None = None
        self._thin_t: list[np.ndarray] = []
        self._thin_vals: list[dict[str, np.ndarray]] = []
        self.done = 0

    @property
    def kept_names(self) -> tuple[str, ...]:
        """The signals kept in memory (those of METRIC_SIGNALS the run records)."""
        return METRIC_SIGNALS

    def consume(self, chunk: Result, k0: int) -> None:
        """Take the chunk of samples k0 .. k0 + len - 1 (a Result of every signal)."""
        if k0 != self.done:
            raise ValueError(f"chunk at sample {k0}, expected {self.done}")
        n = chunk.t.size
        if self._names is None:
            self._start(chunk)
        if self._handle is not None:
            # formatted and written by a thread while the next chunk runs (the loop and
            # the formatter release the GIL); one chunk at a time in flight
            self._wait()
            columns = [chunk.t] + [chunk.signals[name] for name in self._names]
            self._pending = self._writer.submit(self._write, columns)
        if self._npy:
            for handle, values in zip(self._npy, [chunk.t, *(chunk.signals[n]
                                                              for n in self._names)]):
                handle.write(np.ascontiguousarray(values, dtype=np.float64).tobytes())
        if self._pq is not None:
            self._pq.write_table(self._arrow(chunk))
        for name in self.kept:
            self.kept[name][k0:k0 + n] = chunk.signals[name]
        self._thin(chunk, k0)
        self.done += n

    def _arrow(self, chunk: Result):
        import pyarrow as pa

        return pa.table([chunk.t, *(chunk.signals[n] for n in self._names)],
                        schema=self._schema)

    def _write(self, columns) -> None:
        n = columns[0].size
        for i in range(0, n, CSV_BLOCK):
            self._handle.write(csv_rows(columns, i, min(i + CSV_BLOCK, n)))

    def _wait(self) -> None:
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()  # a write's error is raised here

    def _start(self, chunk: Result) -> None:
        self._names = list(chunk.names)
        self.units = dict(chunk.units)
        for name in METRIC_SIGNALS:
            if name in chunk.signals:
                self.kept[name] = np.empty(self.samples)
        if self.csv is not None:
            from concurrent.futures import ThreadPoolExecutor

            self._writer = ThreadPoolExecutor(1)
            self._handle = self.csv.open("wb")
            self._handle.write(csv_header(self._names, self.units))
        if self.npz is not None:
            # each member a .npy of known length: its header now, its data as it comes
            for i in range(len(self._names) + 1):
                handle = self._member(i).open("wb")
                np.lib.format.write_array_header_1_0(handle, {
                    "descr": np.lib.format.dtype_to_descr(np.dtype(np.float64)),
                    "fortran_order": False, "shape": (self.samples,)})
                self._npy.append(handle)
        if self.parquet is not None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            self._schema = pa.schema(
                [pa.field("t", pa.float64(), metadata={"unit": "s"})]
                + [pa.field(n, pa.array(chunk.signals[n][:0]).type,
                            metadata={"unit": self.units[n]}) for n in self._names])
            self._pq = pq.ParquetWriter(self.parquet, self._schema)

    def _member(self, i: int) -> Path:
        """The .npy file of the npz's member i (0: t, then signal_0, signal_1 ...)."""
        return self.npz.with_name(f"{self.npz.name}.{i}.npy")

    def _thin(self, chunk: Result, k0: int) -> None:
        """The chunk's part of the figure's copy (Result.thinned over the whole run)."""
        n = chunk.t.size
        keep = np.zeros(n, bool)
        also = tuple(chunk[a] - chunk["y_d"] for a in ("y", "y_meas")
                     if a in chunk.signals and "y_d" in chunk.signals)
        for y in (*chunk.signals.values(), *also):
            keep[extreme_indices(y, self.bucket)] = True
        if k0 == 0:
            keep[0] = True
        if k0 + n == self.samples:
            keep[-1] = True
        idx = np.flatnonzero(keep)
        self._thin_t.append(chunk.t[idx])
        self._thin_vals.append({k: v[idx] for k, v in chunk.signals.items()})

    def close(self) -> None:
        """Finish writing and close the files (also after a failed run; the npz and the
        Parquet file are whole only after :meth:`finish`)."""
        try:
            self._wait()
        finally:
            if self._writer is not None:
                self._writer.shutdown()
                self._writer = None
            if self._handle is not None:
                self._handle.close()
                self._handle = None
            for handle in self._npy:
                handle.close()

    def finish(self, result: Result) -> None:
        """Write what only the end knows, the events, sample time and info (``result``:
        the streamed run's Result), into the npz and the Parquet file, and close them."""
        import json

        from pneumadrive.results.result import _plain

        self.close()
        info = {k: v for k, v in result.info.items() if k != "streamed"}
        if self.npz is not None:
            import zipfile

            meta = {"units": self.units, "events": [[e.t, e.kind] for e in result.events],
                    "sample_time": result.sample_time, "info": info,
                    "signals": list(self._names)}
            names = ["t"] + [f"signal_{i}" for i in range(len(self._names))]
            with zipfile.ZipFile(self.npz, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
                with z.open("meta.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.array(json.dumps(meta,
                                                                          default=_plain)))
                for i, name in enumerate(names):
                    path = self._member(i)
                    with path.open("rb") as src, \
                            z.open(f"{name}.npy", "w", force_zip64=True) as member:
                        while block := src.read(1 << 22):
                            member.write(block)
                    path.unlink()
            self._npy = []
        if self._pq is not None:
            meta = {"events": [[e.t, e.kind] for e in result.events],
                    "sample_time": result.sample_time, "info": info}
            self._pq.add_key_value_metadata({"pneumadrive": json.dumps(meta, default=_plain)})
            self._pq.close()
            self._pq = None

    def discard(self) -> None:
        """Remove the npz's member files (a failed run: the folder goes anyway)."""
        for i in range(len(self._names or ()) + 1):
            if self.npz is not None:
                self._member(i).unlink(missing_ok=True)

    def result(self, events, sample_time: float, info: dict) -> Result:
        """The streamed run's Result: t and the signals the metrics read, at full rate."""
        return Result(t=np.arange(self.samples) * sample_time, signals=dict(self.kept),
                      units={k: self.units[k] for k in self.kept}, events=list(events),
                      sample_time=sample_time, info={**info, "streamed": True})

    def thinned(self, events, sample_time: float, info: dict) -> Result:
        """The figure's copy of the whole run (what ``Result.thinned`` gives)."""
        signals = {name: np.concatenate([v[name] for v in self._thin_vals])
                   for name in self._names}
        return Result(t=np.concatenate(self._thin_t), signals=signals,
                      units=dict(self.units), events=list(events), sample_time=sample_time,
                      info={**info, "thinned": True})
