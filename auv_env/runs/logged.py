"""What a run's ``timeseries.parquet`` holds: its run id, the logged sets, every N-th sample, its dtype.

The runner and the batch engine log every column at every control sample, and a run's metrics,
verdict and diagnostics are computed from those full-rate signals before anything is written; the
scenario's ``[logging]`` table shapes only the file:

* ``logging.columns``: the sets of :data:`auv_env.core.columns.LOG_SETS` to keep (``["all"]``, the
  default: every column; ``[]``: no time-series file, the summary only). ``t`` and ``run_id`` are
  in every file; a column the column table does not describe is kept only with ``"all"``.
* ``logging.every``: keep every N-th control sample (rows 0, N, 2N, ...).
* ``logging.dtype``: ``float64`` (the default, the logged numbers themselves) or ``float32``.

The file is written in row groups, one per chunk of :data:`auv_env.task.metrics.CHUNK` control
samples (the rows of that chunk that ``logging.every`` keeps), by :class:`SeriesWriter`: the batch
engine writes each chunk as its batch goes, so a worker holds one chunk per run whatever the
duration, and :func:`encode` writes a run held in memory in the same chunks, so the bytes are the
same whichever engine ran it.

Every file starts with ``run_id``, a dictionary-encoded string column (one dictionary entry, an
int32 index per row: a few bytes a file once compressed), so the files of a sweep concatenate into
one table whose rows say which run they are from. :func:`encode` is the one encoder: the process
that writes a run's files and a Dask worker that sends them both use it, so the bytes are the same.
"""

from __future__ import annotations

import dataclasses
import io
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.columns import KEY, log_set
from auv_env.task.metrics import CHUNK, chunks

__all__ = [
    "DTYPES",
    "KEY_COLUMNS",
    "SeriesFile",
    "SeriesWriter",
    "encode",
    "file_names",
    "table",
    "writes_timeseries",
]

#: the storage types ``logging.dtype`` may name
DTYPES = ("float64", "float32")
#: the columns the file holds before the run's own (``run_id``)
KEY_COLUMNS: tuple[str, ...] = tuple(c.name for c in KEY)
_ALL = "all"


def writes_timeseries(logging: Mapping[str, Any] | None) -> bool:
    """Whether a run with these ``[logging]`` settings writes ``timeseries.parquet``."""
    logging = logging or {}
    return bool(logging.get("timeseries", True)) and list(logging.get("columns", [_ALL])) != []


def file_names(names: Any, sets: Any = (_ALL,)) -> list[str]:
    """The names among ``names`` (a run's columns, in order) that the file keeps for ``sets``.

    Args:
        names: the run's column names, in the runner's order.
        sets: the entries of ``logging.columns`` (``"all"`` or names of ``LOG_SETS``).
    """
    names = list(names)
    sets = set(sets)
    if _ALL in sets:
        return names
    out = []
    for name in names:
        try:
            s = log_set(name)
        except KeyError:  # not in the column table (a third-party plant's column): kept with "all"
            continue
        if s is None or s in sets:
            out.append(name)
    return out


def _settings(logging: Mapping[str, Any] | None) -> tuple[int, np.dtype, Any]:
    logging = logging or {}
    return (
        int(logging.get("every", 1)),
        np.dtype(logging.get("dtype", "float64")),
        logging.get("columns", [_ALL]),
    )


def _table(data: Sequence[np.ndarray], names: Sequence[str], run_id: str, every: int) -> Any:
    import pyarrow as pa

    rows = len(data[0]) if len(data) else 0
    ids = pa.DictionaryArray.from_arrays(pa.array(np.zeros(rows, np.int32)), pa.array([run_id], pa.string()))
    out = pa.table([ids, *(pa.array(a) for a in data)], names=[*KEY_COLUMNS, *names])
    return out.replace_schema_metadata({"run_id": run_id, "every": str(every)})


def table(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None = None) -> Any:
    """A run's ``timeseries.parquet`` as a ``pyarrow.Table``: ``run_id``, then the kept columns.

    Args:
        columns: the run's full-rate columns, by name, in the runner's order.
        run_id: the run's id (the first column, and the schema metadata's ``run_id``).
        logging: the run's ``[logging]`` settings (``columns``, ``every``, ``dtype``; absent keys
            take their defaults: every column, every sample, float64).
    """
    every, dtype, sets = _settings(logging)
    names = file_names(columns, sets)
    data = [np.asarray(columns[k], dtype=float)[::every].astype(dtype, copy=False) for k in names]
    return _table(data, names, run_id, every)


class SeriesWriter:
    """Writes a run's ``timeseries.parquet`` chunk by chunk, one row group per chunk.

    Args:
        sink: a path or a writable binary file.
        names: the run's full-rate column names, in the runner's order (the file keeps those
            ``logging.columns`` asks for, :func:`file_names`).
        run_id: the run's id.
        logging: the run's ``[logging]`` settings (``columns``, ``every``, ``dtype``).
    """

    def __init__(
        self, sink: Any, names: Sequence[str], run_id: str, logging: Mapping[str, Any] | None = None
    ):
        import pyarrow.parquet as pq

        self.every, self.dtype, sets = _settings(logging)
        self.names = file_names(names, sets)
        self.run_id = run_id
        empty = _table([np.empty(0, self.dtype) for _ in self.names], self.names, run_id, self.every)
        self._writer = pq.ParquetWriter(sink, empty.schema)
        self.rows = 0  # full-rate rows given so far

    def write(self, columns: Mapping[str, Any]) -> None:
        """Writes the run's next full-rate rows (one row group of those ``logging.every`` keeps)."""
        n = len(columns["t"])
        first = -self.rows % self.every  # the chunk's first kept row: a multiple of every in the run
        self.rows += n
        if first >= n:
            return
        data = [
            np.asarray(columns[k], dtype=float)[first :: self.every].astype(self.dtype, copy=False)
            for k in self.names
        ]
        self._writer.write_table(_table(data, self.names, self.run_id, self.every))

    def close(self) -> None:
        """Finishes the file (a run with no rows: a file of no row, with the schema)."""
        self._writer.close()


@dataclasses.dataclass(frozen=True)
class SeriesFile:
    """A run's ``timeseries.parquet`` already written by :class:`SeriesWriter`, at a temporary path.

    What the batch engine hands on for a run it spooled (``simulate_batch(spool=...)``):
    :func:`auv_env.runs.outputs.write_run` renames it into the run's folder.
    """

    path: str

    def read_bytes(self, remove: bool = True) -> bytes:
        """The file's bytes (and the file removed, unless ``remove`` is false)."""
        with open(self.path, "rb") as f:
            data = f.read()
        if remove:
            os.unlink(self.path)
        return data


def encode(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None = None) -> bytes:
    """A run's full-rate columns as the bytes of its Parquet file (the one encoder of ``timeseries.parquet``).

    Written by :class:`SeriesWriter` in chunks of :data:`~auv_env.task.metrics.CHUNK` rows, as the
    batch engine writes them: the bytes are the same whichever engine ran the run.
    """
    buf = io.BytesIO()
    names = list(columns)
    writer = SeriesWriter(buf, names, run_id, logging)
    n = len(columns["t"]) if "t" in columns else 0
    for lo in chunks(n):
        writer.write({k: np.asarray(columns[k])[lo : lo + CHUNK] for k in writer.names + ["t"]})
    writer.close()
    return buf.getvalue()
