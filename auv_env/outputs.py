"""Result files: per run ``timeseries.parquet`` and ``summary.json``, per sweep ``summary.parquet``.

Layout of an output folder ``DIR``::

    DIR/<run id>/timeseries.parquet   every column of the run (one row per control sample)
    DIR/<run id>/summary.json         resolved scenario, status, metrics, versions, seed, timing
    DIR/summary.parquet               (sweeps) one row per run: run_id, status, error, swept values, metrics

Every file is written under a temporary name in the same folder and then renamed
(``os.replace``), so a reader, or a sweep killed at any instant, never sees a half-written file.
A run's ``summary.json`` is written last: its presence (with a status) marks the run complete.
Temporary files left by a killed process are named ``.<name>.<pid>.tmp`` and are removed by
:func:`remove_stale_temporaries` when a sweep starts again.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import math
import os
import pathlib
import platform
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

TIMESERIES = "timeseries.parquet"
SUMMARY = "summary.json"
SWEEP_SUMMARY = "summary.parquet"
#: the fixed leading columns of a sweep summary
SWEEP_COLUMNS = (
    "run_id", "status", "verdict", "error", "failed_at", "seed", "wall_time_s", "real_time_factor",
)


def versions() -> dict[str, str]:
    """Versions of the testbed and of the libraries that determine the numbers."""
    import mujoco

    try:
        testbed = importlib.metadata.version("auv-testbed")
    except importlib.metadata.PackageNotFoundError:
        import auv_env

        testbed = auv_env.__version__
    return {
        "auv-testbed": testbed,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


# ------------------------------------------------------------------------------------------
# atomic writes


def _temp_path(path: pathlib.Path) -> pathlib.Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def _replacing(path: pathlib.Path) -> Iterator[pathlib.Path]:
    """Yields a temporary file beside ``path``; renamed onto ``path`` if the block succeeds, else removed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_path(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> pathlib.Path:
    """Writes ``data`` to ``path`` atomically (temporary file, fsync, rename)."""
    path = pathlib.Path(path)
    with _replacing(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return path


def atomic_write_json(path: str | os.PathLike, obj: Any) -> pathlib.Path:
    """Writes ``obj`` as indented JSON (non-finite floats as strings, see :func:`to_json`)."""
    return atomic_write_bytes(path, (json.dumps(to_json(obj), indent=2, allow_nan=False) + "\n").encode())


def atomic_write_parquet(path: str | os.PathLike, table: Any) -> pathlib.Path:
    """Writes a ``pyarrow.Table`` to ``path`` atomically."""
    import pyarrow.parquet as pq

    path = pathlib.Path(path)
    with _replacing(path) as tmp:
        pq.write_table(table, tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
    return path


def write_png(fig: Any, path: pathlib.Path, dpi: int) -> pathlib.Path:
    """Saves a matplotlib figure as ``path`` (PNG at ``dpi``), written as ``.<name>.tmp.png`` and renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=dpi)
    tmp.replace(path)
    return path


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this machine (a zombie, killed but not reaped, does not)."""
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True  # no /proc: trust the signal check
    return stat.rpartition(")")[2].split()[0] != "Z"


def remove_stale_temporaries(out_dir: str | os.PathLike) -> list[pathlib.Path]:
    """Removes the temporary files a killed writer left in ``out_dir`` and its run folders.

    A temporary file whose writer (the pid in its name) is still running on this machine is kept.

    Returns:
        The files removed.
    """
    out = pathlib.Path(out_dir)
    removed: list[pathlib.Path] = []
    if not out.is_dir():
        return removed
    for pattern in (".*.tmp", "*/.*.tmp"):
        for p in out.glob(pattern):
            parts = p.name.rsplit(".", 2)
            if len(parts) == 3 and parts[1].isdigit() and _pid_alive(int(parts[1])):
                continue
            if p.is_file():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


def to_json(value: Any) -> Any:
    """A JSON-safe copy: NaN -> None, +-inf -> "inf"/"-inf", numpy scalars and arrays to Python."""
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [to_json(v) for v in value]
    return value


# ------------------------------------------------------------------------------------------
# per run


def run_dir(out_dir: str | os.PathLike, run_id: str) -> pathlib.Path:
    """The folder of one run."""
    return pathlib.Path(out_dir) / run_id


def timeseries_table(columns: Mapping[str, np.ndarray], metadata: Mapping[str, str] | None = None) -> Any:
    """The columns of a run as a ``pyarrow.Table`` (float64 columns, in the run's order)."""
    import pyarrow as pa

    arrays = {k: pa.array(np.asarray(v, dtype=float)) for k, v in columns.items()}
    table = pa.table(arrays)
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    return table


def write_run(
    out_dir: str | os.PathLike,
    run_id: str,
    summary: Mapping[str, Any],
    columns: Mapping[str, np.ndarray] | None,
) -> pathlib.Path:
    """Writes one run's files: ``timeseries.parquet`` (if ``columns``), then ``summary.json``.

    Args:
        out_dir: the output folder.
        run_id: the run's id (its folder name).
        summary: the content of ``summary.json`` (see :func:`make_summary`).
        columns: the time series, or None not to write them.

    Returns:
        The run's folder.
    """
    d = run_dir(out_dir, run_id)
    d.mkdir(parents=True, exist_ok=True)
    if columns is not None:
        atomic_write_parquet(d / TIMESERIES, timeseries_table(columns, {"run_id": run_id}))
    if columns is not None and summary.get("settings", {}).get("logging", {}).get("rerun"):
        from auv_env import recording  # run.rrd (logging.rerun = true), before the summary marks completion

        recording.write_run_recording(d, run_id, summary["settings"], columns)
    atomic_write_json(d / SUMMARY, summary)
    return d


def make_summary(
    *,
    run_id: str,
    settings: Mapping[str, Any],
    swept: Mapping[str, Any],
    source: str,
    status: str,
    error: str | None,
    failed_at: float | None,
    metrics: Mapping[str, float],
    wall_time_s: float | None,
    real_time_factor: float | None,
    timeseries: bool,
    verdict: str | None = None,
) -> dict[str, Any]:
    """The content of a run's ``summary.json``.

    Keys: ``run_id``, ``scenario`` (name), ``source`` (file), ``status`` (``ok`` or ``failed``),
    ``verdict`` (``controlled``, ``lost``, ``surfaced`` or ``diverged``: see :mod:`auv_env.verdict`;
    None gives the one the status alone implies), ``error`` (the reason, or null), ``failed_at``
    (simulation time [s] of the failure, or null), ``seed``, ``wall_time_s`` (the simulation loop
    [s]), ``real_time_factor``, ``metrics``,
    ``swept`` (key path -> value), ``versions``, ``timeseries`` (file name or null) and
    ``settings`` (the resolved scenario).
    """
    return {
        "run_id": run_id,
        "scenario": settings.get("name"),
        "source": source,
        "status": status,
        "verdict": verdict if verdict is not None else ("controlled" if status == "ok" else "diverged"),
        "error": error,
        "failed_at": failed_at,
        "seed": int(settings.get("seed", 0)),
        "wall_time_s": wall_time_s,
        "real_time_factor": real_time_factor,
        "metrics": dict(metrics),
        "swept": dict(swept),
        "versions": versions(),
        "timeseries": TIMESERIES if timeseries else None,
        "settings": dict(settings),
    }


def read_summary(path: str | os.PathLike) -> dict[str, Any] | None:
    """Reads a run's summary (``path`` is the run folder or its summary.json).

    Returns:
        The summary, or None if it is missing, unreadable or has no status (an incomplete run).
    """
    p = pathlib.Path(path)
    if p.is_dir():
        p = p / SUMMARY
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("status") not in ("ok", "failed"):
        return None
    return data


def read_timeseries(run_folder: str | os.PathLike) -> dict[str, np.ndarray]:
    """A run's time series by column name."""
    import pyarrow.parquet as pq

    table = pq.read_table(pathlib.Path(run_folder) / TIMESERIES)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def from_json_float(value: Any) -> float:
    """Inverse of :func:`to_json` for a number (None -> NaN, "inf" -> inf)."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        return float(value)
    return float(value)


# ------------------------------------------------------------------------------------------
# per sweep


def sweep_rows(summaries: Iterable[Mapping[str, Any]], swept_keys: Sequence[str]) -> dict[str, list[Any]]:
    """Columns of a sweep summary from run summaries (each metric a column)."""
    summaries = list(summaries)
    metric_names: list[str] = []
    for s in summaries:
        for k in s.get("metrics", {}):
            if k not in metric_names:
                metric_names.append(k)
    cols: dict[str, list[Any]] = {k: [] for k in SWEEP_COLUMNS}
    for k in swept_keys:
        cols[k] = []
    for k in metric_names:
        cols.setdefault(k, [])
    for s in summaries:
        cols["run_id"].append(s["run_id"])
        cols["status"].append(s["status"])
        cols["verdict"].append(s.get("verdict") or ("controlled" if s["status"] == "ok" else "diverged"))
        cols["error"].append(s.get("error"))
        cols["failed_at"].append(from_json_float(s.get("failed_at")))
        cols["seed"].append(int(s.get("seed", 0)))
        cols["wall_time_s"].append(from_json_float(s.get("wall_time_s")))
        cols["real_time_factor"].append(from_json_float(s.get("real_time_factor")))
        swept = s.get("swept", {})
        for k in swept_keys:
            v = swept.get(k)
            cols[k].append(
                from_json_float(v) if isinstance(v, int | float | None) and not isinstance(v, bool) else v
            )
        metrics = s.get("metrics", {})
        for k in metric_names:
            cols[k].append(from_json_float(metrics.get(k)))
    return cols


def write_sweep_summary(
    out_dir: str | os.PathLike, summaries: Iterable[Mapping[str, Any]], swept_keys: Sequence[str]
) -> pathlib.Path:
    """Writes ``DIR/summary.parquet``, one row per run.

    Columns: run_id, status, verdict, error, failed_at, seed, wall_time_s, real_time_factor, the swept
    values, every metric.
    """
    import pyarrow as pa

    cols = sweep_rows(summaries, swept_keys)
    arrays = {}
    for k, values in cols.items():
        if k in swept_keys and any(isinstance(v, list | str | bool) for v in values):
            arrays[k] = pa.array([json.dumps(to_json(v)) if isinstance(v, list) else v for v in values])
        else:
            arrays[k] = pa.array(values)
    return atomic_write_parquet(pathlib.Path(out_dir) / SWEEP_SUMMARY, pa.table(arrays))


def read_sweep_summary(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """A sweep summary by column."""
    import pyarrow.parquet as pq

    table = pq.read_table(pathlib.Path(out_dir) / SWEEP_SUMMARY)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def default_out_dir() -> pathlib.Path:
    """``runs/`` under the current directory."""
    return pathlib.Path.cwd() / "runs"


__all__ = [
    "SUMMARY",
    "SWEEP_SUMMARY",
    "TIMESERIES",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_parquet",
    "default_out_dir",
    "make_summary",
    "read_summary",
    "read_sweep_summary",
    "read_timeseries",
    "remove_stale_temporaries",
    "run_dir",
    "to_json",
    "versions",
    "write_run",
    "write_sweep_summary",
]
