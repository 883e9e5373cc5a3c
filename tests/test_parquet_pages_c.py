"""The C encoder of the time-series pages under AddressSanitizer and UndefinedBehaviorSanitizer."""

from __future__ import annotations

import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_snappy_and_the_column_chunks_stay_inside_their_buffers(tmp_path):
    """Random inputs, each in a buffer of exactly the size parquet_file.py gives it.

    3,000 inputs of 0-200,000 bytes (random, zeros, short periods, three symbols) and 200 row
    groups of up to 130 columns.
    """
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = tmp_path / "check"
    flags = [
        "-O1",
        "-g",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
        "-fno-omit-frame-pointer",
    ]
    sources = [str(ROOT / "tests" / "c" / "parquet_pages_check.c"), str(ROOT / "src" / "parquet_pages.c")]
    build = subprocess.run([cc, *flags, *sources, "-o", str(exe)], capture_output=True, text=True)
    if build.returncode and "asan" in build.stderr.lower():
        pytest.skip(f"the compiler has no sanitizer runtime: {build.stderr[-300:]}")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stdout[-2000:] + run.stderr[-4000:]
