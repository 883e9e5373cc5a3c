"""Shipped scenarios run once per test process (shared by the verdict and figure tests)."""

import atexit
import functools
import pathlib
import shutil
import tempfile

from auv_env.core import paths
from auv_env.runs import outputs


@functools.cache
def _out() -> str:
    d = tempfile.mkdtemp(prefix="auv-shipped-")
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    return d


@functools.cache
def shipped_run(name: str) -> pathlib.Path:
    """Runs ``scenarios/<name>.toml`` as `auv run` does; returns its run folder."""
    from auv_env.runs import batch
    from auv_env.scenario import load_scenario, single_run

    spec = single_run(load_scenario(paths.scenarios_dir() / f"{name}.toml"))
    batch.run_many([spec], _out(), workers=1, progress=False)
    return outputs.run_dir(_out(), spec.run_id)
