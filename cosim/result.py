"""The result of one run: recorded columns, how it ended, and metadata.

Files are written atomically (a temporary file in the same directory, then
`os.replace`), so a reader never sees a half-written CSV or JSON.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from .errors import closest_hint
from .files import atomic_write

__all__ = ["strict_json", "Result", "COMPLETE", "UNSTABLE", "FAILED"]

COMPLETE = "complete"
UNSTABLE = "unstable"
FAILED = "failed"


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"result metadata value {value!r} of type {type(value).__name__} is not JSON serialisable")


def strict_json(value: object) -> object:
    """``value`` with every non-finite float (NaN, inf) replaced by None, recursively: what
    ``json.dumps(..., allow_nan=False)`` accepts and every JSON reader reads (a strict one
    refuses the NaN and Infinity that ``json`` writes by default)."""
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict_json(value.tolist())
    return value


@dataclass
class Result:
    """Outcome of `Execution.run`.

    Attributes
    ----------
    columns : tuple of str
        ``"time"`` first, then the recorded signals.
    data : numpy.ndarray
        float64, shape (rows, len(columns)): only the rows actually recorded.
    status : {"complete", "unstable", "failed"}
    message : str
        Why the run stopped early; empty when complete.
    t_end : float
        Simulated time reached, t_k+1 after the last completed step k, s.
    steps : int
        Number of completed macro steps.
    latencies : dict of str to int
        ``"src.var -> dst.var"`` -> effective latency in steps.
    meta : dict
        Time grid, algorithm, order, system parameters.
    typed : dict of str to numpy.ndarray
        The columns of variables of another type than Float64, in their own form (int64,
        uint64, bool, or object arrays of str or bytes; `cosim.variable_types`); their
        column in `data` is their number (NaN for strings and bytes).
    types : dict of str to str
        The type name of each column in `typed`.
    """

    columns: tuple[str, ...]
    data: np.ndarray
    status: str
    message: str
    t_end: float
    steps: int
    latencies: dict[str, int] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    typed: dict = field(default_factory=dict)
    types: dict = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """True when the run completed (neither diverged nor failed)."""
        return self.status == COMPLETE

    @property
    def complete(self) -> bool:
        """True when the run reached its stop time."""
        return self.status == COMPLETE

    def column(self, name: str) -> np.ndarray:
        """The recorded values of column `name`, in its type's form (KeyError naming the
        closest columns)."""
        try:
            index = self.columns.index(name)
        except ValueError:
            raise KeyError(f"no column {name!r} in the result" + closest_hint(name, self.columns)) from None
        typed = self.typed.get(name)
        return self.data[:, index] if typed is None else typed

    def __len__(self) -> int:
        return self.data.shape[0]

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the columns as CSV (header row, floats exact to the bit via %.17g; a typed
        column as its type writes it: integers in full, booleans 0/1, strings quoted where
        CSV needs it, bytes in hexadecimal)."""
        if not self.typed:
            from .csv_format import write_rows

            def write(f: IO[bytes]) -> None:
                f.write((",".join(self.columns) + "\n").encode("utf-8"))
                write_rows(f, self.data)
            return atomic_write(path, write, binary=True)
        import csv
        from .variable_types import type_named
        cells = []
        for j, name in enumerate(self.columns):
            typed = self.typed.get(name)
            if typed is None:
                cells.append(["%.17g" % x for x in self.data[:, j]])
            else:
                vtype = type_named(self.types[name])
                cells.append([vtype.text(x) for x in typed])

        def write_typed(f: IO[str]) -> None:
            out = csv.writer(f, lineterminator="\n")
            out.writerow(self.columns)
            out.writerows(zip(*cells))
        return atomic_write(path, write_typed)

    def to_parquet(self, path: str | os.PathLike) -> Path:
        """Write the columns as a Parquet file (pyarrow: the optional extra
        ``wavecosim[parquet]``), for pandas, polars, pyarrow and other readers: the same column
        names in the same order, float64 columns exact to the bit, a typed column in its own
        type (int64, uint64, bool, string, binary); plain encoding, no compression (fig13's
        columns: 3.1 MB; zstd would make 2.6 MB in three times the time).
        ModuleNotFoundError naming the extra without pyarrow."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ModuleNotFoundError:
            raise ModuleNotFoundError(
                "writing Parquet needs pyarrow: pip install 'wavecosim[parquet]' (or pyarrow)"
            ) from None
        from .files import atomic_path
        arrays = []
        for j, name in enumerate(self.columns):
            typed = self.typed.get(name)
            if typed is None:
                arrays.append(pa.array(np.ascontiguousarray(self.data[:, j]), type=pa.float64()))
            else:
                arrays.append(pa.array(list(typed) if typed.dtype == object else typed))
        table = pa.Table.from_arrays(arrays, names=list(self.columns))
        with atomic_path(path, suffix=".parquet") as tmp:
            pq.write_table(table, tmp, compression="none", use_dictionary=False)
        return Path(path)

    def summary(self) -> dict:
        """Everything but the data, as JSON-ready values."""
        return {
            "status": self.status,
            "stable": self.stable,
            "complete": self.complete,
            "message": self.message,
            "t_end": self.t_end,
            "steps": self.steps,
            "rows": len(self),
            "columns": list(self.columns),
            **({"types": dict(self.types)} if self.types else {}),
            "latencies": dict(self.latencies),
            "meta": self.meta,
        }

    def to_json(self, path: str | os.PathLike, extra: dict | None = None) -> Path:
        """Write `summary()` (plus `extra`, whose keys win) as strict JSON: a number that is not
        finite (a ratio with nothing to divide by, a run that ended before a measure could be
        taken) is written as null, which every JSON reader accepts."""
        content = self.summary()
        content.update(extra or {})
        text = json.dumps(strict_json(content), indent=2, default=_json_default, allow_nan=False)
        return atomic_write(path, lambda f: f.write(text + "\n"))

    def __repr__(self) -> str:
        tail = f": {self.message}" if self.message else ""
        return (f"<Result {self.status} at t={self.t_end:.10g} s after {self.steps} steps, "
                f"{len(self)} rows x {len(self.columns)} columns{tail}>")
