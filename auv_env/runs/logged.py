"""What a run's ``timeseries.parquet`` holds: its run id, the logged sets, every N-th sample, its dtype.

The runner and the batch engine log every column at every control sample, and a run's metrics,
verdict and diagnostics are computed from those full-rate signals (chunk by chunk on the batch
engine), whatever the file keeps; the scenario's ``[logging]`` table shapes only the file:

* ``logging.columns``: the sets of :data:`auv_env.core.columns.LOG_SETS` to keep (``["all"]``, the
  default: every column; ``[]``: no time-series file, the summary only). ``t`` and ``run_id`` are
  in every file; a column the column table does not describe is kept only with ``"all"``.
* ``logging.every``: keep every N-th control sample (rows 0, N, 2N, ...).
* ``logging.dtype``: ``float64`` (the default, the logged numbers themselves) or ``float32``.

The file is written in row groups of :data:`ROW_GROUP` kept rows by :class:`SeriesWriter`. The
batch engine appends each run's kept rows to a raw spool file as its batch goes
(:class:`SeriesSpool`: a worker holds one chunk of rows per run, whatever the duration) and writes
the Parquet file from it when the run ends; :func:`encode` writes a run held in memory with the
same writer, so the bytes are the same whichever engine ran it.

Every file starts with ``run_id``, a dictionary-encoded string column (one dictionary entry, an
int32 index per row: a few bytes a file once compressed), so the files of a sweep concatenate into
one table whose rows say which run they are from. :func:`encode` is the one encoder: the process
that writes a run's files and a Dask worker that sends them both use it, so the bytes are the same.
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import functools
import hashlib
import io
import os
import shutil
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import files
from auv_env.core.columns import KEY, log_set
from auv_env.runs.parquet_file import ParquetFile

__all__ = [
    "Stacked",
    "DTYPES",
    "KEY_COLUMNS",
    "ROW_GROUP",
    "SeriesFile",
    "SeriesSpool",
    "STATISTICS",
    "SeriesWriter",
    "encode",
    "file_names",
    "numeric_array",
    "string_array",
    "table",
    "write",
    "writes_timeseries",
]

#: the storage types ``logging.dtype`` may name
DTYPES = ("float64", "float32")
#: the columns the file holds before the run's own (``run_id``)
KEY_COLUMNS: tuple[str, ...] = tuple(c.name for c in KEY)
_ALL = "all"
#: rows of a ``timeseries.parquet`` row group (of the rows the file keeps; the last one shorter)
ROW_GROUP = 10_000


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


def numeric_array(a: np.ndarray) -> Any:
    """A 1-D float64, float32 or int32 NumPy array as an Arrow array of the same values, no nulls.

    Built from the array's buffer, as ``pa.array`` builds it (NaN stays a value), without
    ``pa.array``'s look for pandas objects, which imports pandas into the process at its first
    call (0.4-0.5 s: every sweep worker paid it).
    """
    import pyarrow as pa

    a = np.ascontiguousarray(a)
    kinds = {"float64": pa.float64, "float32": pa.float32, "int32": pa.int32, "int64": pa.int64}
    return pa.Array.from_buffers(kinds[a.dtype.name](), len(a), [None, pa.py_buffer(a)])


def string_array(values: Sequence[str | None]) -> Any:
    """Python strings (None: null) as an Arrow string array from its buffers (see :func:`numeric_array`)."""
    import pyarrow as pa

    data = [v.encode() if v is not None else b"" for v in values]
    offsets = np.zeros(len(data) + 1, np.int32)
    np.cumsum([len(d) for d in data], out=offsets[1:])
    valid = np.array([v is not None for v in values], dtype=bool)
    nulls = int(len(values) - valid.sum())
    bitmap = pa.py_buffer(np.packbits(valid, bitorder="little")) if nulls else None
    return pa.Array.from_buffers(
        pa.string(),
        len(values),
        [bitmap, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))],
        null_count=nulls,
    )


def _run_ids(rows: int, run_id: str) -> Any:
    import pyarrow as pa

    return pa.DictionaryArray.from_arrays(numeric_array(np.zeros(rows, np.int32)), string_array([run_id]))


def _table(data: Sequence[np.ndarray], names: Sequence[str], run_id: str, every: int) -> Any:
    import pyarrow as pa

    rows = len(data[0]) if len(data) else 0
    out = pa.table([_run_ids(rows, run_id), *(numeric_array(a) for a in data)], names=[*KEY_COLUMNS, *names])
    return out.replace_schema_metadata({"run_id": run_id, "every": str(every)})


@functools.lru_cache(maxsize=64)
def _schema(names: tuple[str, ...], dtype: str) -> Any:
    """The file's schema for these kept columns and storage type, without its metadata.

    A sweep's runs share one: building it from an empty table took a quarter of a short run's write.
    """
    return _table([np.empty(0, np.dtype(dtype)) for _ in names], names, "", 1).schema.remove_metadata()


def _arrow_schema(names: tuple[str, ...], dtype: str, run_id: str, every: int) -> bytes:
    """The file's Arrow schema with its metadata, serialized as Arrow stores it (``ARROW:schema``).

    Serializing it took about 0.1 ms a file; the run id is the one part that changes within a sweep,
    so the bytes are made once per run-id length with a stand-in of that length, and the run's id
    written over it (the same bytes as serializing, tested).
    """
    encoded = run_id.encode()
    blob, stand_in = _arrow_schema_with(names, dtype, len(encoded), every)
    if blob is None:  # the stand-in also occurs elsewhere: serialized for this run
        schema = _schema(names, dtype).with_metadata({"run_id": run_id, "every": str(every)})
        return schema.serialize().to_pybytes()
    return blob.replace(stand_in, encoded)


def _arrow_schema_text(names: tuple[str, ...], dtype: str, run_id: str, every: int) -> bytes:
    """The footer's ``ARROW:schema``: :func:`_arrow_schema`'s bytes in base64.

    The base64 of the stand-in's bytes is made once too; a run's text is that with the groups of
    three bytes that hold its run id encoded anew (about 10 us a file for the whole text).
    """
    encoded = run_id.encode()
    blob, stand_in = _arrow_schema_with(names, dtype, len(encoded), every)
    if blob is None:
        return base64.b64encode(_arrow_schema(names, dtype, run_id, every))
    text, at = _schema_text_of(blob, stand_in)
    lo, hi = at - at % 3, min(len(blob), -(-(at + len(encoded)) // 3) * 3)
    window = blob[lo:at] + encoded + blob[at + len(encoded) : hi]
    return text[: lo // 3 * 4] + base64.b64encode(window) + text[-(-hi // 3) * 4 :]


@functools.lru_cache(maxsize=64)
def _schema_text_of(blob: bytes, stand_in: bytes) -> tuple[bytes, int]:
    """(the base64 of ``blob``, where ``stand_in`` starts in it)."""
    return base64.b64encode(blob), blob.index(stand_in)


@functools.lru_cache(maxsize=64)
def _arrow_schema_with(
    names: tuple[str, ...], dtype: str, length: int, every: int
) -> tuple[bytes | None, bytes]:
    stand_in = b"\x7f" * length
    schema = _schema(names, dtype).with_metadata({"run_id": stand_in.decode(), "every": str(every)})
    blob = schema.serialize().to_pybytes()
    return (blob if blob.count(stand_in) == 1 else None), stand_in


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


class Stacked:
    """(column, row) blocks of the same rows, one after the other: one block, not copied into one.

    What the batch engine hands a run's file for a chunk whose rows are not written again (the
    last chunk of the C loop's log, any chunk of the Python loop's): the rows of its columns and
    those of its diagnostics, which the file's pages then copy once. It has
    a block's ``shape`` and ``dtype``, and its rows cut as ``block[:, a:b]`` are one again.
    """

    __slots__ = ("dtype", "parts", "shape")

    def __init__(self, parts: Sequence[np.ndarray]):
        self.parts = tuple(parts)
        self.shape = (sum(p.shape[0] for p in self.parts), self.parts[0].shape[1])
        self.dtype = self.parts[0].dtype

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key: tuple[slice, slice]) -> Stacked:
        columns, rows = key
        if columns != slice(None):
            raise IndexError("a Stacked block's rows are cut, not its columns")
        return Stacked([p[:, rows] for p in self.parts])

    def array(self) -> np.ndarray:
        """The block as one array (a copy)."""
        return np.concatenate(self.parts)

    def copy_into(self, out: np.ndarray) -> None:
        """Copies the block into ``out``, a (column, row) array of its shape."""
        at = 0
        for p in self.parts:
            np.copyto(out[at : at + p.shape[0]], p)
            at += p.shape[0]


def _whole(block: Any) -> np.ndarray:
    """A block as one array: a :class:`Stacked` one joined, any other as it is."""
    return block.array() if isinstance(block, Stacked) else block


class SeriesWriter:
    """Writes a run's ``timeseries.parquet`` from its full-rate rows given in order, in row groups.

    The rows ``logging.every`` keeps go into row groups of :data:`ROW_GROUP` rows each (the last
    one shorter), whatever pieces the rows come in: the file's bytes depend only on the run.
    At most one row group is buffered.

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
        self.every, self.dtype, sets = _settings(logging)
        self.names = file_names(names, sets)
        self.run_id = run_id
        footer = {"run_id": run_id.encode(), "every": str(self.every).encode()}
        footer["ARROW:schema"] = _arrow_schema_text(tuple(self.names), self.dtype.str, run_id, self.every)
        # a path: the encoder's writes (a long row group, or the short ones held with the footer) go
        # straight through, hashed as they go (the run's manifest record, without reading the file back)
        self._own = _HashedFile(sink) if isinstance(sink, (str, os.PathLike)) else None
        self._writer = ParquetFile(self._own or sink, self.names, self.dtype, run_id, footer, STATISTICS)
        self.rows = 0  # full-rate rows given so far
        self._pending: list[np.ndarray] = []  # kept rows not yet written: (columns, rows) blocks
        self._pending_rows = 0

    def kept(self, columns: Mapping[str, Any], block: np.ndarray | None = None) -> np.ndarray:
        """The next full-rate rows' kept rows as one contiguous block of the file's dtype.

        (columns, rows), as the file's pages take them and as a :class:`SeriesSpool` appends them:
        stacked in one call.

        ``block``: the first columns of ``columns`` as one float64 (column, row) array, in their
        order (the batch engine's chunk of a run), or a :class:`Stacked` one; the kept rows are then
        taken from it with one index, not column by column, and are ``block`` itself where it is
        all that is kept (a :class:`Stacked` block then too).
        """
        n = len(columns["t"])
        first = -self.rows % self.every  # the first kept row: a multiple of ``every`` in the run
        self.rows += n
        shape = (len(self.names), len(range(first, n, self.every)))
        if not self.names:
            return np.empty(shape, self.dtype)
        if block is None:
            kept = [np.asarray(columns[k], dtype=float)[first :: self.every] for k in self.names]
            return np.stack(kept).astype(self.dtype, copy=False)
        given = tuple(columns)
        if len(given) > len(block):  # columns added to the chunk after it was gathered (diag.*)
            more = [np.asarray(columns[k], dtype=float) for k in given[len(block) :]]
            block = np.concatenate((_whole(block), np.stack(more)))
        at = _kept_rows(given, tuple(self.names))
        if isinstance(block, Stacked):
            if at is None and not first and self.every == 1 and block.dtype == self.dtype:
                return block  # all of it, as it is: the file's pages copy it
            block = block.array()
        out = block if at is None else block[at]
        if first or self.every > 1:
            out = out[:, first :: self.every]
        out = out.astype(self.dtype, copy=False)
        return np.ascontiguousarray(out)

    def write(self, columns: Mapping[str, Any]) -> None:
        """Adds the run's next full-rate rows (at least ``t`` and the kept columns)."""
        self.write_kept(self.kept(columns))

    def write_kept(self, block: np.ndarray) -> None:
        """Adds kept rows already cast, a (columns, rows) block (see :meth:`kept`)."""
        if block.shape[1]:
            self._pending.append(block)
            self._pending_rows += block.shape[1]
        while self._pending_rows >= ROW_GROUP:
            self._flush(ROW_GROUP)

    def _flush(self, rows: int) -> None:
        pending = self._pending
        block = np.concatenate([_whole(p) for p in pending], axis=1) if len(pending) > 1 else pending[0]
        head, rest = block[:, :rows], block[:, rows:]
        self._writer.write_group(head)
        self._pending = [rest] if rest.shape[1] else []
        self._pending_rows = rest.shape[1]

    def close(self) -> None:
        """Writes the last row group and finishes the file (no row: a file of none, with the schema)."""
        try:
            if self._pending_rows:
                self._flush(self._pending_rows)
            self._writer.close()
        finally:
            if self._own is not None:
                self._own.close()

    @property
    def record(self) -> dict[str, Any] | None:
        """``{"size", "sha256"}`` of the file written to a path (None: written to a file object)."""
        return self._own.record() if self._own is not None else None


@functools.lru_cache(maxsize=64)
def _kept_rows(given: tuple[str, ...], kept: tuple[str, ...]) -> np.ndarray | None:
    """The rows of a block of the ``given`` columns that are the ``kept`` ones (None: all, in order)."""
    if kept == given:
        return None
    at = {name: r for r, name in enumerate(given)}
    return np.array([at[name] for name in kept], dtype=np.intp)


class SeriesSpool:
    """A run's kept rows appended to a raw file as its batch goes, made its Parquet file at the end.

    A Parquet row group needs all its rows of a column together, and a batch of many runs holding
    a row group of rows each would hold memory that grows with the batch (9 MB a run of 118
    columns); a spool keeps only an open file. Each piece goes to the raw file as it comes, a
    (column, row) block of the file's dtype, and :meth:`finish` then writes the run's
    ``timeseries.parquet`` with one :class:`SeriesWriter` (the same bytes as :func:`encode`), one
    run at a time, reading the pieces back one at a time: neither side transposes a piece. A run
    whose rows come in one piece (a run of one chunk: a short run) is held as that piece and
    written from it, with no raw file at all.

    Args:
        raw: the path of the raw file (made at the second piece; removed by :meth:`finish` and
            :meth:`discard`).
        names: as for :class:`SeriesWriter`.
        run_id: as for :class:`SeriesWriter`.
        logging: as for :class:`SeriesWriter`.
    """

    def __init__(self, raw: str, names: Sequence[str], run_id: str, logging: Mapping[str, Any] | None = None):
        self.raw = raw
        self.args = (list(names), run_id, logging)
        self._rows = _RowCounter(names, logging)
        self._held: np.ndarray | None = None  # the first piece, until a second one comes
        self._file: Any = None
        self._pieces: list[int] = []  # the rows of each piece in the raw file, in order

    def write(self, columns: Mapping[str, Any], block: np.ndarray | None = None) -> None:
        """Appends the run's next full-rate rows (their kept rows, in the file's dtype).

        ``block``: as for :meth:`SeriesWriter.kept`.
        """
        piece = self._rows.kept(columns, block=block)
        if self._file is None and self._held is None:
            self._held = piece
            return
        if self._file is None:
            self._file = open(self.raw, "wb")  # noqa: SIM115 (open across the batch's chunks; closed in finish)
            self._append(self._held)
            self._held = None
        self._append(piece)

    def _append(self, piece: np.ndarray) -> None:
        if piece.shape[1]:
            for part in piece.parts if isinstance(piece, Stacked) else (piece,):
                self._file.write(memoryview(np.ascontiguousarray(part)))
            self._pieces.append(piece.shape[1])

    def finish(self, path: str, folder: str | None = None) -> SeriesFile:
        """Writes the run's Parquet file at ``path`` from the raw rows; removes the raw file.

        ``folder``: the staging folder ``path`` lies in, as its only file (:attr:`SeriesFile.folder`).
        """
        writer = SeriesWriter(path, *self.args)
        if self._file is None:  # one piece, held: no raw file
            if self._held is not None:
                writer.write_kept(self._held)
                self._held = None
            writer.close()
            return SeriesFile(path, writer.record, folder)
        self._file.close()
        width = len(writer.names)
        with open(self.raw, "rb") as f:  # one piece read at a time (a memory map would count it all)
            for rows in self._pieces:
                writer.write_kept(np.fromfile(f, writer.dtype, rows * width).reshape(width, rows))
        writer.close()
        os.unlink(self.raw)
        return SeriesFile(path, writer.record, folder)

    def discard(self) -> None:
        """Closes and removes the raw file (the run did not finish in its batch)."""
        self._held = None
        if self._file is not None:
            self._file.close()
            with contextlib.suppress(OSError):
                os.unlink(self.raw)


class _RowCounter(SeriesWriter):
    """:meth:`SeriesWriter.kept` without a file (what a :class:`SeriesSpool` holds and appends)."""

    def __init__(self, names: Sequence[str], logging: Mapping[str, Any] | None):  # noqa: D107
        self.every, self.dtype, sets = _settings(logging)
        self.names = file_names(names, sets)
        self.rows = 0


@dataclasses.dataclass(frozen=True)
class SeriesFile:
    """A run's ``timeseries.parquet`` already written by :class:`SeriesWriter`, at a temporary path.

    What the batch engine hands on for a run it spooled (``simulate_batch(spool=...)``):
    :func:`auv_env.runs.outputs.write_run` takes it into the run's folder.
    """

    path: str
    #: ``{"size", "sha256"}`` of the bytes written (the manifest's record), if known
    record: dict[str, Any] | None = None
    #: the run's staging folder that the file was written into, its only file
    #: (:func:`auv_env.runs.outputs.stage_folder`; None: the file lies on its own)
    folder: str | None = None

    def read_bytes(self, remove: bool = True) -> bytes:
        """The file's bytes (and the file and its folder removed, unless ``remove`` is false)."""
        with open(self.path, "rb") as f:
            data = f.read()
        if remove:
            self.remove()
        return data

    def remove(self) -> None:
        """Removes the file, and its staging folder with it."""
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.path)


class _HashedFile:
    """A binary file opened for writing that hashes what is written to it (SHA-256) as it goes."""

    def __init__(self, path: str | os.PathLike):
        self._fd: int | None = files.create_new(path)  # each write straight to the file: no buffer
        self._hash = hashlib.sha256()
        self._size = 0

    def write(self, data: Any) -> None:  # noqa: D102
        self.writelines((data,))

    def writelines(self, pieces: Sequence[Any]) -> None:  # noqa: D102
        for data in pieces:
            self._hash.update(data)
            self._size += memoryview(data).nbytes
        if self._fd is None:
            raise ValueError("write to a closed file")
        files.write_all(self._fd, pieces)

    def close(self) -> None:  # noqa: D102
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)

    def record(self) -> dict[str, Any]:
        """The written bytes' ``{"size", "sha256"}`` (as :func:`auv_env.runs.outputs.file_record`)."""
        return {"size": self._size, "sha256": self._hash.hexdigest()}


def write(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None, sink: Any) -> None:
    """Writes a run's full-rate columns as its Parquet file to ``sink`` (a path or a binary file).

    Row groups of :data:`ROW_GROUP` rows by :class:`SeriesWriter`, as the batch engine writes them:
    the bytes are the same whichever engine ran the run; at most one row group is held beside the
    columns.
    """
    names = list(columns)
    writer = SeriesWriter(sink, names, run_id, logging)
    n = len(columns["t"]) if "t" in columns else 0
    step = ROW_GROUP * writer.every
    for lo in range(0, n, step):
        writer.write({k: np.asarray(columns[k])[lo : lo + step] for k in {*writer.names, "t"}})
    writer.close()


def encode(columns: Mapping[str, Any], run_id: str, logging: Mapping[str, Any] | None = None) -> bytes:
    """A run's full-rate columns as the bytes of its Parquet file (the bytes :func:`write` writes)."""
    buf = io.BytesIO()
    write(columns, run_id, logging, buf)
    return buf.getvalue()


#: the kept columns given min / max statistics (for readers that skip files or row groups);
#: ``run_id`` always has them
STATISTICS = ("t",)
