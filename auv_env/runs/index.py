"""The index of a sweep's complete runs, ``DIR/index.jsonl``: a resume reads one file, not every run folder.

One JSON line per run committed, appended by the process that runs the sweep after the run's folder
is committed (``summary.json`` last) and swapped in (:func:`auv_env.runs.outputs.write_run`): the
run's summary without its ``settings`` (they stay in its ``summary.json``), and the size and
modification time [ns] of ``summary.json`` and of every file its manifest lists. A later line for
the same run replaces an earlier one. Appends are buffered and written at least every
:data:`FLUSH_S` seconds and when the sweep ends: a run whose entry a kill lost is found by the
full check of its folder, as any run the index does not hold.

The index is a cache of the run folders, never their truth. An entry counts only while each of
those files still has the size and modification time it records (a few ``stat`` calls a run): a
run whose file was deleted, truncated or rewritten since is not in the index any more, and the
sweep reads its folder and checks it in full (:func:`auv_env.runs.outputs.verify_run`: sizes and
SHA-256), as it does for a run the index does not hold (killed between the commit and the append,
or written by an older version). ``auv sweep --verify`` checks every run's checksums whatever the
index says. A line cut short by a kill is skipped; the index is rewritten (atomically) without
such lines and superseded entries when the sweep ends.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import time
from collections.abc import Iterator, Mapping
from typing import Any

from auv_env.core import jsonvalues
from auv_env.core.files import atomic_write_bytes

__all__ = ["INDEX", "Index"]

INDEX = "index.jsonl"
#: the longest time [s] an appended entry waits in the buffer before it is written to the file
FLUSH_S = 0.5
_SUMMARY = "summary.json"  # outputs.SUMMARY (outputs imports this module's layer peers, not the reverse)


def _stat(path: str | pathlib.Path) -> list[int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def _entry_text(entry: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    """An entry's line: the summary's own one-line text where it has one without settings.

    A summary :func:`auv_env.runs.outputs.write_run` returned (``text``: its values as the run's
    ``summary.json`` holds them) is not encoded again.
    """
    text = getattr(summary, "text", None)
    if isinstance(text, str) and "settings" not in summary:
        stat = jsonvalues.dumps(entry["stat"], compact=True, allow_nan=False)
        return f'{{"summary":{text},"stat":{stat}}}'
    return jsonvalues.dumps(entry, compact=True, allow_nan=False)


class Index:
    """A sweep folder's index: read when the sweep starts, appended as its runs complete.

    Args:
        out_dir: the sweep's output folder (its ``index.jsonl`` need not exist).
    """

    def __init__(self, out_dir: str | os.PathLike):
        self.out = pathlib.Path(out_dir)
        self.path = self.out / INDEX
        self.entries: dict[str, dict[str, Any]] = {}
        self._stale = False  # lines to drop when the index is rewritten (cut short, superseded)
        self._file: Any = None
        self._flushed = 0.0
        try:
            data = self.path.read_bytes()
        except OSError:
            return
        for line in data.splitlines():
            try:
                entry = json.loads(line)
                rid = entry["summary"]["run_id"]
            except (ValueError, KeyError, TypeError):
                self._stale = True
                continue
            if rid in self.entries:
                self._stale = True
            self.entries[rid] = entry
        if data and not data.endswith(b"\n"):
            self._stale = True

    def complete(self, run_id: str) -> dict[str, Any] | None:
        """The run's summary (without ``settings``) if its entry still matches its files, else None."""
        entry = self.entries.get(run_id)
        if entry is None:
            return None
        folder = self.out / run_id
        for name, recorded in entry["stat"].items():
            if _stat(folder / name) != recorded:
                return None
        return entry["summary"]

    def add(self, summary: Mapping[str, Any]) -> None:
        """Appends the entry of a run whose folder was just committed (a summary with ``files``).

        A summary that was not written (no ``files``: its write failed) or whose ``summary.json``
        is not there is not indexed.
        """
        files = summary.get("files")
        if not isinstance(files, Mapping):
            return
        rid = summary["run_id"]
        folder = os.path.join(self.out, rid)  # strings: a Path a file cost about 2 us more
        stat = {}
        for name in (_SUMMARY, *files):
            s = _stat(os.path.join(folder, name))
            if s is None:
                return
            stat[name] = s
        kept = summary if "settings" not in summary else {k: v for k, v in summary.items() if k != "settings"}
        entry = {"summary": kept, "stat": stat}
        if rid in self.entries:
            self._stale = True
        self.entries[rid] = entry
        with self._named():
            if self._file is None:
                self._file = open(self.path, "ab+")  # noqa: SIM115 (held for the sweep, closed by close())
                if self._file.tell():
                    self._file.seek(-1, os.SEEK_END)
                    if self._file.read(1) != b"\n":
                        self._file.write(b"\n")  # after a line cut short by a kill
            self._file.write(_entry_text(entry, summary).encode() + b"\n")
            now = time.monotonic()
            if now - self._flushed > FLUSH_S:  # batched appends: an entry lost to a kill costs one full check
                self._file.flush()
                self._flushed = now

    @contextlib.contextmanager
    def _named(self) -> Iterator[None]:
        """An OSError inside (a buffered write or flush on a full disk has no file name) names the index."""
        try:
            yield
        except OSError as exc:
            if exc.filename:
                raise
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from exc

    def close(self) -> None:
        """Flushes the appended lines to disk; rewrites the index without stale lines if it has some."""
        if self._file is not None:
            f, self._file = self._file, None
            with self._named():
                try:
                    f.flush()
                    os.fsync(f.fileno())
                finally:
                    with contextlib.suppress(OSError):  # its buffer could not be written: dropped
                        f.close()
        if self._stale and self.out.is_dir():
            lines = (
                json.dumps(e, separators=(",", ":"), allow_nan=False) + "\n" for e in self.entries.values()
            )
            atomic_write_bytes(self.path, "".join(lines).encode())
            self._stale = False
