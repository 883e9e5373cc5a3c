"""Result files: per run ``timeseries.parquet`` and ``summary.json``, per sweep ``summary.parquet``.

Layout of an output folder ``DIR``::

    DIR/<run id>/timeseries.parquet   run_id, then the run's logged columns (one row per logged sample)
    DIR/<run id>/summary.json         resolved scenario, status, metrics, versions, seed, timing
    DIR/<run id>/failed.json          a failed rerun of a complete ``ok`` run: its summary (kept beside it)
    DIR/summary.parquet               (sweeps) one row per run: run_id, status, error, swept values, metrics

Every file is written under a temporary name in the same folder and then renamed
(``os.replace``), so a reader, or a sweep killed at any instant, never sees a half-written file.
A run's files are written into a temporary folder ``.<run id>.<pid>.tmp`` beside its folder and
swapped in when they are all written, so an existing run folder is replaced only by a complete
new run; a failed run never replaces a complete ``ok`` one: its summary goes to ``failed.json``
in the ``ok`` run's folder instead. A run's ``summary.json`` (written last) marks it complete and
records the size and SHA-256 of every other file of the run (``files``); :func:`verify_run`
checks them, so a restart recomputes a run whose files were truncated or deleted since.
Temporaries left by a killed process (``.<name>.<pid>.tmp``) are removed by
:func:`remove_stale_temporaries` when a sweep starts again. :func:`sweep_lock` admits one sweep
per output folder at a time.

:func:`write_run` is the one output pipeline (stage, data, commit the summary last, swap in): the
process that ran the run calls it with the columns, the Dask client with the bytes a worker made
with :func:`encode_timeseries`; ``docs/outputs.md`` describes the protocol and every column.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import importlib.metadata
import json
import os
import pathlib
import platform
import shutil
import time
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import jsonvalues
from auv_env.core.files import atomic_write_bytes, atomic_write_parquet, create_new, replacing, write_all
from auv_env.core.jsonvalues import TO_JSON_TOKENS, from_json_float, replace_nonfinite, to_json
from auv_env.core.pieced_text import PiecedText
from auv_env.core.version import __version__
from auv_env.runs import logged
from auv_env.scenario.resolve import KeyPath
from auv_env.task import verdict as verdict_lib

TIMESERIES = "timeseries.parquet"
SUMMARY = "summary.json"
#: the summary of a failed run whose folder holds a complete ``ok`` run of the same id (kept)
FAILED = "failed.json"
SWEEP_SUMMARY = "summary.parquet"
#: the fixed leading columns of a sweep summary
SWEEP_COLUMNS = (
    "run_id",
    "status",
    "verdict",
    "error",
    "failed_at",
    "seed",
    "wall_time_s",
    "real_time_factor",
)


def versions() -> dict[str, str]:
    """Versions of the testbed and of the libraries that determine the numbers (a fresh dict)."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    """The versions, read once per process.

    The installed package's metadata does not change while the process runs, and reading it
    (``importlib.metadata.version``) took about 10 ms a run, paid by every run of a batch.
    """
    import mujoco

    try:
        testbed = importlib.metadata.version("auv-testbed")
    except importlib.metadata.PackageNotFoundError:  # a source checkout, not installed
        testbed = __version__
    return {
        "auv-testbed": testbed,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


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


def remove_stale_temporaries(
    out_dir: str | os.PathLike, runs: Iterable[str] | None = None
) -> list[pathlib.Path]:
    """Removes the temporary files a killed writer left in ``out_dir`` and its run folders.

    A temporary file whose writer (the pid in its name) is still running on this machine is kept.

    Args:
        out_dir: the output folder.
        runs: the run folders to look into (None: every one). Inside a run's folder a writer makes
            a temporary only for a failed rerun's ``failed.json``; a sweep that ends looks into the
            folders of its runs that did not end ``ok`` (each folder listed cost about 40 us a run).

    Returns:
        The files removed.
    """
    out = pathlib.Path(out_dir)
    removed: list[pathlib.Path] = []
    if not out.is_dir():
        return removed
    inside: Iterable[pathlib.Path] = out.glob("*/.*.tmp")
    if runs is not None:
        inside = [p for r in runs if (out / r).is_dir() for p in (out / r).glob(".*.tmp")]
    for found in (out.glob(".*.tmp"), inside):
        for p in found:
            parts = p.name.rsplit(".", 2)
            if len(parts) == 3 and parts[1].isdigit() and _pid_alive(int(parts[1])):
                continue
            if p.is_dir() and not p.is_symlink():
                old = p.name.endswith(f"{_OLD}.{parts[1]}.tmp") if len(parts) == 3 else False
                target = p.parent / p.name[1:].rsplit(".", 3 if old else 2)[0]
                if old and not target.exists():  # killed between the two renames of a swap
                    os.replace(p, target)
                else:
                    shutil.rmtree(p, ignore_errors=True)
                removed.append(p)
            elif p.is_file():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


# ------------------------------------------------------------------------------------------
# per run


_OLD = ".old"


def check_run_name(run_id: str) -> str:
    """``run_id`` if it is a safe folder name (one path component, not hidden, printable).

    Raises:
        ValueError: a name that would leave the output folder or clash with temporaries.
    """
    if (
        not isinstance(run_id, str)
        or not run_id
        or run_id in (".", "..")
        or run_id.startswith(".")
        or any(c in run_id for c in "/\\\0")
        or not run_id.isprintable()
        or len(run_id.encode()) > 200
    ):
        raise ValueError(f"run id {run_id!r} is not a safe folder name")
    return run_id


def run_dir(out_dir: str | os.PathLike, run_id: str) -> pathlib.Path:
    """The folder of one run.

    Raises:
        ValueError: ``run_id`` is not a safe folder name (see :func:`check_run_name`).
    """
    return pathlib.Path(out_dir) / check_run_name(run_id)


def file_record(path: pathlib.Path) -> dict[str, Any]:
    """``{"size": bytes, "sha256": hex}`` of a file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return {"size": size, "sha256": h.hexdigest()}


def bytes_record(data: bytes) -> dict[str, Any]:
    """:func:`file_record` of the file that holds ``data`` (without reading it back)."""
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def verify_run(folder: str | os.PathLike, summary: Mapping[str, Any]) -> str | None:
    """Checks a complete run's files against the sizes and checksums its summary records.

    Returns:
        None if every recorded file is there, whole and unchanged; else what is wrong (one line).
    """
    folder = pathlib.Path(folder)
    files = summary.get("files")
    if not isinstance(files, Mapping):  # a summary from before checksums: the files must exist
        name = summary.get("timeseries")
        if isinstance(name, str) and not (folder / name).is_file():
            return f"{name} is missing"
        return None
    for name, rec in files.items():
        p = folder / name
        if not p.is_file():
            return f"{name} is missing"
        if not isinstance(rec, Mapping):
            return f"{name}: no size and checksum recorded"
        size = p.stat().st_size
        if size != rec.get("size"):
            return f"{name} has {size} bytes, {rec.get('size')} recorded"
        if file_record(p)["sha256"] != rec.get("sha256"):
            return f"{name} differs from its recorded checksum"
    return None


def timeseries_table(columns: Mapping[str, np.ndarray], metadata: Mapping[str, str] | None = None) -> Any:
    """The columns of a run as a ``pyarrow.Table`` (float64 columns, in the run's order)."""
    import pyarrow as pa

    arrays = {k: pa.array(np.asarray(v, dtype=float)) for k, v in columns.items()}
    table = pa.table(arrays)
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    return table


def encode_timeseries(
    columns: Mapping[str, np.ndarray], run_id: str, logging: Mapping[str, Any] | None = None
) -> bytes:
    """A run's ``timeseries.parquet`` as bytes (:func:`auv_env.runs.logged.encode`).

    ``run_id`` first, then the columns ``logging`` (the run's ``[logging]`` settings) keeps. A
    cluster worker sends these to the process that writes the run (:func:`write_run`'s
    ``timeseries_bytes``): :func:`write_run` encodes the columns it is given the same way, so the
    file is byte for byte the same.
    """
    if isinstance(columns, logged.SeriesFile):  # written already, chunk by chunk: its bytes
        return columns.read_bytes()
    return logged.encode(columns, run_id, logging)


def write_run(
    out_dir: str | os.PathLike,
    run_id: str,
    summary: Mapping[str, Any],
    columns: Mapping[str, np.ndarray] | logged.SeriesFile | None,
    timeseries_bytes: bytes | None = None,
    sync: bool = True,
    with_settings: bool = True,
) -> dict[str, Any]:
    """Writes one run's files: the one output pipeline of every executor (in process, workers, Dask).

    The protocol, in order (a kill at any moment leaves the old run or the new one, never a mix):

    1. stage: a fresh folder ``.<run id>.<pid>.tmp`` beside the run's folder;
    2. data: ``timeseries.parquet`` (if ``columns`` or ``timeseries_bytes``), then the files
       derived from it (``run.rrd`` when ``logging.rerun`` is set), written into the staging
       folder (no temporary names there: the folder is swapped in only when it is whole);
    3. commit: ``summary.json`` last (:func:`write_summary_file`), with ``files`` (size and
       SHA-256 of every other file, of the bytes written, not read back): a summary with a
       status marks the run complete, and :func:`verify_run` checks the files against it;
    4. swap: the staging folder replaces the run's folder (:func:`_swap_in`); on any error the
       staging folder is removed and an existing run folder stays as it was.

    A failed run (``summary["status"] == "failed"``) whose folder holds a complete ``ok`` run of
    the same id (its files verified) does not replace it: only its summary is written, atomically,
    to ``failed.json`` in that folder (no time series), and the returned summary says so with
    ``"failed_file": "failed.json"``. A later complete run replaces the folder, ``failed.json``
    with it.

    Args:
        out_dir: the output folder.
        run_id: the run's id (its folder name).
        summary: the content of ``summary.json`` (see :func:`make_summary`).
        columns: the time series (full rate: the file keeps what the summary's
            ``settings.logging`` asks, see :mod:`auv_env.runs.logged`), or the file the batch
            engine wrote for them (a :class:`~auv_env.runs.logged.SeriesFile`: written into
            this run's staging folder, :func:`stage_folder`, that folder is the stage; else the
            file is renamed into a fresh one), or None not to write them.
        timeseries_bytes: the time series already encoded by :func:`encode_timeseries` (instead
            of ``columns``).
        sync: fsync each file before the swap. A sweep passes False: a kill still leaves the
            old run or the new one, and a run an operating-system crash cut short fails its
            manifest's size or checksum check and is recomputed (two fsyncs cost a 1 s run more
            than its physics).
        with_settings: return the summary with its ``settings``. A sweep passes False: what it
            keeps of a run (:attr:`auv_env.runs.batch.BatchReport.summaries`, the index) leaves
            them in the run's ``summary.json``, and their JSON-safe copy (their text read back) is
            work it does not need.

    Returns:
        The summary as its ``summary.json`` holds it (NaN as None, inf as "inf"), with ``files``
        (name -> size and SHA-256) added; without ``settings`` where ``with_settings`` is False.
    """
    final = run_dir(out_dir, run_id)
    if summary.get("status") == "failed" and _complete_ok(final, run_id):
        if isinstance(columns, logged.SeriesFile):  # not kept: the complete run stays
            columns.remove()
        kept, text = summary_json({**summary, "timeseries": None, "files": {}}, _text_only(with_settings))
        atomic_write_bytes(final / FAILED, text, sync)
        return {**kept, "failed_file": FAILED}
    # a file the batch engine wrote into this run's staging folder: that folder is the stage
    series = columns if isinstance(columns, logged.SeriesFile) else None
    in_stage = series is not None and series.folder is not None and _is_stage_of(series.folder, final)
    with _staged(final, made=in_stage) as stage:
        records: dict[str, dict[str, Any]] = {}
        unrecorded = False  # a file in the stage that ``records`` does not hold
        if timeseries_bytes is not None:
            _write_new(stage / TIMESERIES, timeseries_bytes, sync)
            records[TIMESERIES] = bytes_record(timeseries_bytes)
        elif isinstance(columns, logged.SeriesFile):  # written chunk by chunk: in place, or renamed there
            if sync:
                with open(columns.path, "rb") as f:
                    os.fsync(f.fileno())
            if not in_stage:
                os.replace(columns.path, stage / TIMESERIES)
                columns.remove()  # its own folder, if it had one
            if columns.record is not None:  # hashed as it was written: not read back
                records[TIMESERIES] = columns.record
            unrecorded = columns.record is None
            columns = None
        elif columns is not None:  # written row group by row group: no second copy of the file in memory
            logging = summary.get("settings", {}).get("logging")
            with replacing(stage / TIMESERIES) as tmp, open(tmp, "wb") as f:
                logged.write(columns, run_id, logging, f)
                f.flush()
                if sync:
                    os.fsync(f.fileno())
            unrecorded = True
        if summary.get("settings", {}).get("logging", {}).get("rerun") and (stage / TIMESERIES).exists():
            # rerun-sdk is heavy (about 0.8 s): loaded only for a run that asks for run.rrd
            from auv_env.views import recording

            if columns is None:
                columns = read_timeseries(stage)
            recording.write_run_recording(stage, run_id, summary["settings"], columns)
            unrecorded = True
        # the stage holds only the files recorded here, unless one was written without a record
        # (the columns encoded into it, a spooled file not hashed, run.rrd): then it is listed
        written = _commit(stage, summary, records, sync, scan=unrecorded, with_settings=with_settings)
    return written


def _complete_ok(folder: pathlib.Path, run_id: str) -> bool:
    """Whether ``folder`` holds a complete ``ok`` run of ``run_id`` (its files verified)."""
    s = read_summary(folder)
    return (
        s is not None
        and s.get("status") == "ok"
        and s.get("run_id") == run_id
        and verify_run(folder, s) is None
    )


def stage_folder(out_dir: str | os.PathLike, run_id: str) -> str:
    """The staging folder of this process for run ``run_id`` in ``out_dir``: ``.<run id>.<pid>.tmp``."""
    return os.path.join(out_dir, f".{run_id}.{os.getpid()}.tmp")


def make_stage(stage: str | os.PathLike) -> None:
    """Makes the staging folder ``stage`` (:func:`stage_folder`) anew, and its output folder if missing."""
    try:
        os.mkdir(stage)
    except FileNotFoundError:  # the output folder is not there yet
        pathlib.Path(stage).parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(stage)
    except FileExistsError:  # left by a process of this id that was killed
        shutil.rmtree(stage)
        os.mkdir(stage)


@contextlib.contextmanager
def _staged(final: pathlib.Path, made: bool = False) -> Iterator[pathlib.Path]:
    """The run's staging folder (:func:`stage_folder`): swapped in at ``final`` if the block succeeds.

    Made anew, unless ``made`` (the batch engine made it, holding the run's time series); removed if
    the block fails.
    """
    stage = pathlib.Path(stage_folder(final.parent, final.name))
    if not made:
        make_stage(stage)
    swapped = False
    try:
        yield stage
        _swap_in(stage, final)
        swapped = True
    finally:
        if not swapped:
            shutil.rmtree(stage, ignore_errors=True)


def _is_stage_of(folder: str, final: pathlib.Path) -> bool:
    """Whether ``folder`` is the staging folder of the run at ``final`` (the same path, or a link)."""
    stage = stage_folder(final.parent, final.name)
    if os.path.abspath(folder) == os.path.abspath(stage):
        return True
    return os.path.lexists(stage) and os.path.samefile(folder, stage)


def _commit(
    stage: pathlib.Path,
    summary: Mapping[str, Any],
    records: Mapping[str, Any],
    sync: bool = True,
    scan: bool = True,
    with_settings: bool = True,
) -> dict[str, Any]:
    """Writes ``summary.json`` into ``stage``, last, with the manifest of every file written before it.

    ``records`` holds the records already known (of bytes this process wrote); with ``scan``, the
    other files of the stage (written by a library, e.g. ``run.rrd``) are found, read back and
    hashed; without it, the stage holds the recorded files alone.
    """
    if scan:
        with os.scandir(stage) as entries:
            names = sorted(e.name for e in entries if e.is_file())
    else:
        names = sorted(records)
    files = {n: records[n] if n in records else file_record(stage / n) for n in names}
    written, text = summary_json({**summary, "files": files}, _text_only(with_settings))
    write_summary_file(stage / SUMMARY, text, sync)
    return written


def _text_only(with_settings: bool) -> tuple[str, ...]:
    return () if with_settings else ("settings",)


def write_summary_file(path: pathlib.Path, text: bytes, sync: bool = True) -> None:
    """Writes a run's ``summary.json`` (its commit) into its staging folder: the run's last file."""
    _write_new(path, text, sync)


def _write_new(path: pathlib.Path, data: bytes, sync: bool) -> None:
    """Writes a file of a staging folder (no temporary name: the folder is swapped in only when whole)."""
    fd = create_new(path, exclusive=True)
    try:
        write_all(fd, (data,))
        if sync:
            os.fsync(fd)
    finally:
        os.close(fd)


@functools.lru_cache(maxsize=256)
def _key_text(key: str) -> str:
    """A top-level key's part of its ``summary.json`` line (the keys are the same in every run)."""
    return f"  {json.dumps(key)}: "


#: the JSON text of a summary's scalar values of these types, as the C encoder writes it (no call)
_SCALARS: dict[type, Any] = {
    str: json.encoder.encode_basestring_ascii,
    type(None): lambda v: "null",
    bool: lambda v: "true" if v else "false",
    int: int.__repr__,
}


class WrittenSummary(dict):
    """A summary as :func:`summary_json` returns it, with ``text``: its JSON on one line.

    The text of the returned keys (those of ``text_only`` left out), each value as the file holds
    it: what the sweep index stores of the run (:class:`auv_env.runs.index.Index`), without encoding
    the summary again in the process that keeps the index.
    """

    __slots__ = ("text",)

    def __reduce__(self) -> tuple[Any, ...]:
        # as a plain dict and its text (a dict subclass's default pickle took twice as long)
        return _written_summary, (dict(self), getattr(self, "text", None))


def _written_summary(values: dict[str, Any], text: str | None) -> WrittenSummary:
    out = WrittenSummary(values)
    if text is not None:
        out.text = text
    return out


def summary_json(summary: Mapping[str, Any], text_only: Collection[str] = ()) -> tuple[WrittenSummary, bytes]:
    """(the summary as its file holds it, the file's bytes): one top-level key a line, values compact.

    NaN is null and +-inf is "inf" / "-inf" (:func:`auv_env.core.jsonvalues.to_json`). Each
    top-level value is encoded as it is, by the C encoder; one with a NaN or an inf inside (a run's
    metrics, its settings' infinite limits) then has those tokens replaced in its text, and its
    JSON-safe value is that text read back. Only a value with a numpy number in it is converted first.
    The keys in ``text_only`` are written but left out of the returned summary (their JSON-safe
    values are not made).
    """
    safe = WrittenSummary()
    lines = []
    kept_lines = []
    swept = summary.get("swept")
    for k, v in summary.items():
        try:
            if k == "settings" and k in text_only and type(v) is dict and type(swept) is dict:
                text = _settings_text(tuple(swept)).text(v)  # a sweep's: in pieces around its swept fields
            elif type(v) is dict and (flat := _flat_json_safe(v)) is not None:  # metrics: no tokens
                line = _key_text(k) + jsonvalues.dumps(flat)
                if k not in text_only:
                    safe[k] = flat
                    kept_lines.append(line)
                lines.append(line)
                continue
            else:
                text = _SCALARS[type(v)](v) if type(v) in _SCALARS else jsonvalues.dumps(v)
        except (TypeError, ValueError):  # numpy values, mixed key types: the JSON-safe copy
            v = to_json(v)
            text = json.dumps(v, allow_nan=False)
        else:
            fixed = replace_nonfinite(text, TO_JSON_TOKENS)
            if fixed is not text:
                text = fixed
                if k not in text_only:
                    v = json.loads(fixed)
        line = _key_text(k) + text
        if k not in text_only:
            safe[k] = v
            kept_lines.append(line)
        lines.append(line)
    safe.text = "{" + ",".join(kept_lines) + "}"
    return safe, ("{\n" + ",\n".join(lines) + "\n}\n").encode()


_PLAIN = (str, int, bool, type(None))


def _flat_json_safe(table: dict[str, Any]) -> dict[str, Any] | None:
    """A table of plain values with its NaNs None and its infs "inf" / "-inf", as :func:`to_json` has them.

    The table itself where it has none; None where a value is not a float, int, bool, string or
    None (a nested table, a list, a numpy number) or a key is not a string. Its JSON is then what
    the C encoder writes, with no token to replace and no text to read back (a run's metrics: about
    20 numbers, half of them NaN in a short run).
    """
    out = None
    for key, v in table.items():
        if type(key) is not str:
            return None
        if type(v) is float:
            if v - v == 0.0:  # finite
                continue
            if out is None:
                out = dict(table)
            out[key] = None if v != v else ("inf" if v > 0 else "-inf")
        elif type(v) not in _PLAIN:
            return None
    return table if out is None else out


def _settings_encode(value: Any) -> str:
    return jsonvalues.dumps(value)


@functools.lru_cache(maxsize=64)
def _settings_text(swept: tuple[str, ...]) -> PiecedText:
    """The settings' text of a sweep's runs, whose swept keys are ``swept``: in pieces around them.

    Each swept key's field (the whole list for ``key[i]``) and the seed are the fields; the text
    is the encoder's, the non-finite tokens replaced after (as for any value of the summary).
    """
    sites = {KeyPath.parse(key).keys for key in swept}
    return PiecedText([*sorted(sites), ("seed",)], _settings_encode)


def _swap_in(new: pathlib.Path, final: pathlib.Path) -> None:
    """Puts the complete folder ``new`` at ``final``, replacing what was there."""
    try:  # nothing at final (a new run), or an empty folder: one rename
        os.rename(new, final)
        return
    except OSError:  # a run's folder (not empty), a file or a link there
        pass
    if final.is_dir() and not final.is_symlink():
        old = final.with_name(f".{final.name}{_OLD}.{os.getpid()}.tmp")
        os.replace(final, old)
        os.replace(new, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        if final.exists() or final.is_symlink():
            final.unlink()
        os.replace(new, final)


# ------------------------------------------------------------------------------------------
# one sweep per output folder

LOCK = ".lock"
_HELD: dict[str, list[Any]] = {}


class FolderBusyError(RuntimeError):
    """Another process is writing into the output folder."""


@contextlib.contextmanager
def sweep_lock(out_dir: str | os.PathLike) -> Iterator[None]:
    """Holds ``DIR/.lock`` (an advisory ``flock``, released by the kernel when the process dies).

    Re-entrant within a process.

    Raises:
        FolderBusyError: another process holds it (the message names that process).
    """
    out = pathlib.Path(out_dir)
    key = str(out.resolve())
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    path = out / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        try:
            holder = os.pread(fd, 4096, 0).decode(errors="replace").strip()
        finally:
            os.close(fd)
        who = f" ({holder})" if holder else ""
        raise FolderBusyError(
            f"{out}: another sweep is writing into this folder{who}; wait for it to finish or use "
            "another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}".encode(), 0)
        _HELD[key] = [fd, 0]
        yield
    finally:
        _HELD.pop(key, None)
        os.close(fd)  # releases the lock (children that inherited the descriptor hold it on)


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
    overrides: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The content of a run's ``summary.json``.

    Keys: ``run_id``, ``scenario`` (name), ``source`` (file), ``status`` (``ok`` or ``failed``),
    ``verdict`` (``controlled``, ``lost``, ``surfaced`` or ``diverged``: see :mod:`auv_env.task.verdict`;
    None gives the one the status alone implies), ``error`` (the reason, or null), ``failed_at``
    (simulation time [s] of the failure, or null), ``seed``, ``wall_time_s`` (the simulation loop
    [s]), ``real_time_factor``, ``metrics``,
    ``swept`` (key path -> value), ``versions``, ``timeseries`` (file name or null),
    ``overrides`` (key path -> the command-line option that set it: ``--set KEY=VALUE``, ``--runs N``),
    ``flags`` (warnings beside the verdict, see :func:`auv_env.task.verdict.flags`) and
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
        "overrides": dict(overrides or {}),
        "flags": verdict_lib.flags(metrics, settings) if status == "ok" else [],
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
    except (OSError, ValueError, RecursionError):  # unreadable, not JSON, nested too deep
        return None
    if not isinstance(data, dict) or data.get("status") not in ("ok", "failed"):
        return None
    return data


def read_timeseries(run_folder: str | os.PathLike) -> dict[str, np.ndarray]:
    """A run's time series by column name (float64 arrays; the ``run_id`` column left out)."""
    import pyarrow.parquet as pq

    table = pq.read_table(pathlib.Path(run_folder) / TIMESERIES)
    return {
        name: table.column(name).to_numpy().astype(float, copy=False)
        for name in table.column_names
        if name not in logged.KEY_COLUMNS
    }


# ------------------------------------------------------------------------------------------
# per sweep


def sweep_rows(summaries: Iterable[Mapping[str, Any]], swept_keys: Sequence[str]) -> dict[str, list[Any]]:
    """Columns of a sweep summary from run summaries (each metric a column).

    Built column by column (a list per column in one pass over the runs).
    """
    summaries = list(summaries)
    metric_names: list[str] = []
    seen: set[str] = set()
    metrics = [s.get("metrics", {}) for s in summaries]
    for m in metrics:
        for k in m:
            if k not in seen:
                seen.add(k)
                metric_names.append(k)
    num = _summary_float
    cols: dict[str, list[Any]] = {k: [_FIXED[k](s) for s in summaries] for k in SWEEP_COLUMNS}
    swept = [s.get("swept", {}) for s in summaries]
    for k in swept_keys:
        values = [sw.get(k) for sw in swept]
        cols[k] = [v if isinstance(v, bool) or not isinstance(v, int | float | None) else num(v)
                   for v in values]  # fmt: skip
    for k in metric_names:
        cols.setdefault(k, [num(m.get(k)) for m in metrics])
    return cols


def _summary_float(value: Any) -> float:
    """:func:`~auv_env.core.jsonvalues.from_json_float`, a float as it is (most values)."""
    return value if type(value) is float else from_json_float(value)


#: each fixed column's value of a run summary (:data:`SWEEP_COLUMNS`)
_FIXED: dict[str, Callable[[Mapping[str, Any]], Any]] = {
    "run_id": lambda s: s["run_id"],
    "status": lambda s: s["status"],
    "verdict": verdict_lib.of_summary,
    "error": lambda s: s.get("error"),
    "failed_at": lambda s: _summary_float(s.get("failed_at")),
    "seed": lambda s: int(s.get("seed", 0)),
    "wall_time_s": lambda s: _summary_float(s.get("wall_time_s")),
    "real_time_factor": lambda s: _summary_float(s.get("real_time_factor")),
}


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
            values = [json.dumps(to_json(v)) if isinstance(v, list) else v for v in values]
        arrays[k] = _column(values)
    return atomic_write_parquet(pathlib.Path(out_dir) / SWEEP_SUMMARY, pa.table(arrays))


def _column(values: list[Any]) -> Any:
    """A summary column as the Arrow array ``pa.array(values)`` infers, built from buffers where it can.

    Strings, numbers and None (null) are built from their buffers (:func:`logged.numeric_array`,
    :func:`logged.string_array`), which keeps pandas out of the process (``pa.array`` imports it);
    anything else (booleans, mixed kinds, integers past int64) goes through ``pa.array``.
    """
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if not present:
        return pa.nulls(len(values))
    if all(type(v) is str for v in present):
        return logged.string_array(values)
    ints = all(type(v) is int for v in present)
    if ints and not all(-(2**63) <= v < 2**63 for v in present):
        return pa.array(values)
    if ints or all(type(v) in (int, float) for v in present):
        kind = np.int64 if ints else np.float64
        data = logged.numeric_array(np.array([0 if v is None else v for v in values], kind))
        if len(present) == len(values):
            return data
        valid = pa.py_buffer(np.packbits(np.array([v is not None for v in values]), bitorder="little"))
        return pa.Array.from_buffers(
            data.type, len(values), [valid, data.buffers()[1]], len(values) - len(present)
        )
    return pa.array(values)


def read_sweep_summary(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """A sweep summary by column."""
    import pyarrow.parquet as pq

    table = pq.read_table(pathlib.Path(out_dir) / SWEEP_SUMMARY)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def default_out_dir() -> pathlib.Path:
    """``runs/`` under the current directory."""
    return pathlib.Path.cwd() / "runs"


__all__ = [
    "FAILED",
    "SUMMARY",
    "SWEEP_SUMMARY",
    "TIMESERIES",
    "check_run_name",
    "default_out_dir",
    "encode_timeseries",
    "bytes_record",
    "file_record",
    "make_stage",
    "make_summary",
    "read_summary",
    "read_sweep_summary",
    "stage_folder",
    "read_timeseries",
    "remove_stale_temporaries",
    "run_dir",
    "summary_json",
    "sweep_lock",
    "verify_run",
    "versions",
    "write_run",
    "write_summary_file",
    "write_sweep_summary",
]
