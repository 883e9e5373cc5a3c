"""What a run's ``timeseries.parquet`` holds: its run id, the logged sets, every N-th sample, its dtype.

The runner and the batch engine log every column at every control sample, and a run's metrics,
verdict and diagnostics are computed from those full-rate signals before anything is written; the
scenario's ``[logging]`` table shapes only the file:

* ``logging.columns``: the sets of :data:`auv_env.core.columns.LOG_SETS` to keep (``["all"]``, the
  default: every column; ``[]``: no time-series file, the summary only). ``t`` and ``run_id`` are
  in every file; a column the column table does not describe is kept only with ``"all"``.
* ``logging.every``: keep every N-th control sample (rows 0, N, 2N, ...).
* ``logging.dtype``: ``float64`` (the default, the logged numbers themselves) or ``float32``.

Every file starts with ``run_id``, a dictionary-encoded string column (one dictionary entry, an
int32 index per row: a few bytes a file once compressed), so the files of a sweep concatenate into
one table whose rows say which run they are from. :func:`encode` is the one encoder: the process
that writes a run's files and a Dask worker that sends them both use it, so the bytes are the same.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_env.core.columns import KEY, log_set

__all__ = ["DTYPES", "KEY_COLUMNS", "encode", "file_names", "table", "writes_timeseries"]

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


def table(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None = None) -> Any:
    """A run's ``timeseries.parquet`` as a ``pyarrow.Table``: ``run_id``, then the kept columns.

    Args:
        columns: the run's full-rate columns, by name, in the runner's order.
        run_id: the run's id (the first column, and the schema metadata's ``run_id``).
        logging: the run's ``[logging]`` settings (``columns``, ``every``, ``dtype``; absent keys
            take their defaults: every column, every sample, float64).
    """
    import pyarrow as pa

    logging = logging or {}
    every = int(logging.get("every", 1))
    dtype = np.dtype(logging.get("dtype", "float64"))
    names = file_names(columns, logging.get("columns", [_ALL]))
    data = [np.asarray(columns[k], dtype=float)[::every].astype(dtype, copy=False) for k in names]
    rows = len(data[0]) if data else 0
    ids = pa.DictionaryArray.from_arrays(pa.array(np.zeros(rows, np.int32)), pa.array([run_id], pa.string()))
    out = pa.table([ids, *(pa.array(a) for a in data)], names=[*KEY_COLUMNS, *names])
    return out.replace_schema_metadata({"run_id": run_id, "every": str(every)})


def encode(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None = None) -> bytes:
    """:func:`table` as the bytes of a Parquet file (the one encoder of ``timeseries.parquet``)."""
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table(columns, run_id, logging), buf, **WRITE_OPTIONS)
    return buf.getvalue()


#: Parquet writer options: dictionary encoding for ``run_id`` only (tried on every float column it
#: found no repeats worth it and took 40 % of a 1 s run's write, 75 % of a 100 s run's), statistics
#: (min / max, for readers that skip files or row groups) for the key columns and ``t``
WRITE_OPTIONS: dict[str, Any] = {
    "use_dictionary": [*KEY_COLUMNS],
    "write_statistics": [*KEY_COLUMNS, "t"],
}
