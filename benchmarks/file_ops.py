"""What the file system takes for the steps a sweep makes for each run's files, one step at a time.

Usage::

    taskset -c 0 python benchmarks/file_ops.py                 # in a temporary folder under /tmp
    taskset -c 0 python benchmarks/file_ops.py --dir OUT --n 4000

Each step is done ``--n`` times in a fresh folder (each on its own names, made beforehand where the
step needs them) and its wall time and system (kernel) time printed per call: making a folder, making
a file (empty, then with 4 kB, then with 86 kB: a 1 s run's ``summary.json`` and
``timeseries.parquet``), renaming a file in its folder and into a sub-folder, renaming a folder. A
sweep makes per run a staging folder, its two files in it, and renames the folder into place
(``auv_env.runs.outputs.write_run``).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time


def _steps(base: str, data: dict[str, bytes]) -> dict[str, tuple]:
    def make_file(size: str):
        def step(i: int) -> None:
            fd = os.open(f"{base}/d/f{i}", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
            if data[size]:
                os.write(fd, data[size])
            os.close(fd)

        return step

    def files(n: int) -> None:
        for i in range(n):
            os.close(os.open(f"{base}/d/f{i}", os.O_WRONLY | os.O_CREAT, 0o666))

    def folders(n: int) -> None:
        for i in range(n):
            os.mkdir(f"{base}/r{i}")

    return {
        "make a folder": (None, lambda i: os.mkdir(f"{base}/r{i}")),
        "make an empty file": (None, make_file("0")),
        "make a 4 kB file": (None, make_file("4k")),
        "make an 86 kB file": (None, make_file("86k")),
        "rename a file in its folder": (files, lambda i: os.rename(f"{base}/d/f{i}", f"{base}/d/g{i}")),
        "rename a file into a sub-folder": (
            lambda n: (files(n), folders(n)),
            lambda i: os.rename(f"{base}/d/f{i}", f"{base}/r{i}/g"),
        ),
        "rename a folder": (folders, lambda i: os.rename(f"{base}/r{i}", f"{base}/s{i}")),
    }


def main(argv: list[str] | None = None) -> int:
    """Measures and prints the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", default=None, help="the folder to work in (default: a temporary one)")
    ap.add_argument("--n", type=int, default=2000, help="calls per step (default: %(default)s)")
    args = ap.parse_args(argv)
    root = tempfile.mkdtemp(prefix="auv-file-ops-", dir=args.dir)
    data = {"0": b"", "4k": os.urandom(4000), "86k": os.urandom(86000)}
    print(f"{args.n} calls a step in {root}")
    try:
        for label, (prepare, step) in _steps(f"{root}/w", data).items():
            shutil.rmtree(f"{root}/w", ignore_errors=True)
            os.makedirs(f"{root}/w/d")
            if prepare is not None:
                prepare(args.n)
            r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
            for i in range(args.n):
                step(i)
            wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF)
            kernel = 1e6 * (r1.ru_stime - r0.ru_stime) / args.n
            print(f"{label:>32} {1e6 * wall / args.n:7.1f} us a call ({kernel:5.1f} us in the kernel)")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
