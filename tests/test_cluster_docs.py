"""The guide's cluster commands are valid, checked without a cluster.

The dask-jobqueue script builds its job script, and every option of the ``dask`` and ``auv sweep``
command lines the section shows exists.
"""

from __future__ import annotations

import contextlib
import io
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guide" / "sweeps.md"


def _cluster_section() -> str:
    text = PAGE.read_text(encoding="utf-8")
    return text.split("\n## On a cluster\n", 1)[1].split("\n## ", 1)[0]


def _cluster_script() -> str:
    [block] = re.findall(r"```python title=\"cluster\.py[^\n]*\n(.*?)```", _cluster_section(), flags=re.S)
    return block


@pytest.mark.parametrize(
    ("cluster", "expected"),
    [
        ("SLURMCluster", ["#SBATCH --cpus-per-task=32", "#SBATCH -t 04:00:00"]),
        ("PBSCluster", ["#PBS -l select=1:ncpus=32", "#PBS -l walltime=04:00:00"]),
    ],
)
def test_the_jobqueue_script_prints_its_job_script(cluster, expected, monkeypatch):
    """``python cluster.py --print``: the job script of one node, 32 one-thread worker processes."""
    pytest.importorskip("dask_jobqueue")
    script = _cluster_script()
    if cluster != "SLURMCluster":  # "PBSCluster for PBS: the same arguments"
        assert f"{cluster} for" in script
        script = script.replace("SLURMCluster", cluster)
    monkeypatch.setattr(sys, "argv", ["cluster.py", "--print"])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(script, "docs/guide/sweeps.md:cluster.py", "exec"), {"__name__": "__main__"})
    job = out.getvalue()
    for line in expected:
        assert line in job
    worker = next(line for line in job.splitlines() if "dask_worker" in line)
    assert "--nworkers 32" in worker and "--nthreads 1" in worker and "--nanny" in worker
    assert re.search(r" tcp://[^ ]+:\d+ ", worker)  # the scheduler the script started


def _help(command: str) -> str:
    if command == "auv sweep":
        args = [sys.executable, "-m", "auv_env.cli", "sweep", "--help"]
    else:
        args = [sys.executable, "-m", "dask", *command.split()[1:], "--help"]
    res = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_every_option_of_the_cluster_command_lines_exists():
    """Each ``--option`` of a ``dask scheduler``, ``dask worker``, ``dask ssh`` or ``auv sweep`` line."""
    text = _cluster_section()
    uses: dict[str, set[str]] = {}
    for command, rest in re.findall(r"(dask (?:scheduler|worker|ssh)|auv sweep)\b([^\n\"&|`]*)", text):
        uses.setdefault(command, set()).update(re.findall(r"(--[a-z][a-z-]*)", rest))
    assert set(uses) == {"dask scheduler", "dask worker", "dask ssh", "auv sweep"}
    assert {"--nworkers", "--nthreads", "--memory-limit"} <= uses["dask worker"]
    for command, options in uses.items():
        shown = set(re.findall(r"(--[a-z][a-z-]*)", _help(command)))
        assert options <= shown, (command, options - shown)
