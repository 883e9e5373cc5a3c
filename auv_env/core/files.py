"""Files written whole or not at all: a temporary file beside the target, fsync, rename.

A reader never sees a half-written file; a writer killed mid-way leaves only its temporary
(``.<name>.<pid>.tmp``), which :func:`auv_env.runs.outputs.remove_stale_temporaries` clears.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
from collections.abc import Iterator, Sequence
from typing import Any

from auv_env.core.jsonvalues import to_json


def temp_path(path: pathlib.Path) -> pathlib.Path:
    """The temporary file a writer in this process uses for ``path``: ``.<name>.<pid>.tmp`` beside it."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def replacing(path: pathlib.Path) -> Iterator[pathlib.Path]:
    """Yields a temporary file beside ``path``; renamed onto ``path`` if the block succeeds, else removed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes, sync: bool = True) -> pathlib.Path:
    """Writes ``data`` to ``path`` atomically (temporary file, fsync unless ``sync`` is False, rename).

    Without the fsync a reader, or a process killed at any instant, still sees the old file or the
    new one whole; only an operating-system crash or power loss may then leave the new name with
    less data (a writer that records sizes and checksums, as a run's manifest does, finds it).
    """
    path = pathlib.Path(path)
    with replacing(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            if sync:
                os.fsync(f.fileno())
    return path


def atomic_write_json(path: str | os.PathLike, obj: Any, sync: bool = True) -> pathlib.Path:
    """Writes ``obj`` as indented JSON (non-finite floats as strings, see :func:`to_json`)."""
    text = json.dumps(to_json(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write_bytes(path, text.encode(), sync)


def atomic_write_parquet(path: str | os.PathLike, table: Any) -> pathlib.Path:
    """Writes a ``pyarrow.Table`` to ``path`` atomically."""
    import pyarrow.parquet as pq

    path = pathlib.Path(path)
    with replacing(path) as tmp:
        pq.write_table(table, tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
    return path


#: the most buffers one ``writev`` call takes (POSIX's IOV_MAX on Linux)
_IOV_MAX = 1024


def create_new(path: str | os.PathLike, exclusive: bool = False) -> int:
    """A file descriptor open for writing at ``path``, a new empty file (``exclusive``: none may be there).

    Without Python's file object around it: :func:`write_all` writes to it, ``os.close`` closes it
    (the object's ``fstat``, ``isatty`` and ``tell`` calls are three system calls a file).

    Raises:
        FileExistsError: ``exclusive`` and a file is there; OSError as ``open`` raises it.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC | (os.O_EXCL if exclusive else os.O_TRUNC)
    return os.open(path, flags, 0o666)


def write_all(fd: int, pieces: Sequence[Any]) -> None:
    """Writes every byte of ``pieces`` (bytes-like, each contiguous) to ``fd``, in order.

    One ``writev`` call for up to :data:`_IOV_MAX` pieces; a short write is carried on from where it
    stopped.
    """
    views = [v for v in (memoryview(p).cast("B") for p in pieces) if len(v)]
    while views:
        batch = views[:_IOV_MAX]
        done = os.writev(fd, batch) if len(batch) > 1 else os.write(fd, batch[0])
        while views and done >= len(views[0]):
            done -= len(views.pop(0))
        if views and done:
            views[0] = views[0][done:]


def write_png(fig: Any, path: pathlib.Path, dpi: int) -> pathlib.Path:
    """Saves a matplotlib figure as ``path`` (PNG at ``dpi``), written as ``.<name>.tmp.png`` and renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=dpi)
    tmp.replace(path)
    return path
