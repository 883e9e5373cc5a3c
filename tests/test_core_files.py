"""Files written through a bare file descriptor: every byte, in order, whatever the system call writes."""

from __future__ import annotations

import os

import numpy as np
import pytest

from auv_env.core import files


def _pieces():
    rng = np.random.default_rng(5)
    out = [b"PAR1", b"", bytearray(b"xyz"), np.arange(1000, dtype=np.float64), memoryview(b"tail")]
    out += [rng.bytes(int(n)) for n in rng.integers(0, 50, 2500)]  # more pieces than one writev takes
    return out


def _expected(pieces):
    return b"".join(memoryview(p).cast("B").tobytes() for p in pieces)


def _written(path, pieces):
    fd = files.create_new(path)
    try:
        files.write_all(fd, pieces)
    finally:
        os.close(fd)
    return path.read_bytes()


def test_write_all_writes_every_piece_in_order(tmp_path):
    pieces = _pieces()
    assert _written(tmp_path / "f", pieces) == _expected(pieces)


@pytest.mark.parametrize("most", [1, 7, 4096])
def test_write_all_carries_on_after_short_writes(tmp_path, monkeypatch, most):
    """A write or writev that takes fewer bytes than given is continued from where it stopped."""
    real_write, calls = os.write, []

    def short_write(fd, data):
        calls.append(1)
        return real_write(fd, bytes(memoryview(data)[:most]))

    def short_writev(fd, views):
        calls.append(len(views))
        return short_write(fd, b"".join(bytes(v) for v in views)[:most])

    monkeypatch.setattr(os, "write", short_write)
    monkeypatch.setattr(os, "writev", short_writev)
    pieces = _pieces()[:40]
    assert _written(tmp_path / "f", pieces) == _expected(pieces)
    assert max(calls) <= 1024


def test_create_new_truncates_or_refuses_an_existing_file(tmp_path):
    (tmp_path / "f").write_bytes(b"old contents")
    fd = files.create_new(tmp_path / "f")
    os.close(fd)
    assert (tmp_path / "f").read_bytes() == b""
    with pytest.raises(FileExistsError):
        files.create_new(tmp_path / "f", exclusive=True)
    with pytest.raises(FileNotFoundError):
        files.create_new(tmp_path / "missing" / "f")
