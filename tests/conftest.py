"""Shared test set-up: headless rendering, and the source tree importable for `python -m pytest`.

Fixtures: ``local_dask_cluster``.
"""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture()
def local_dask_cluster():
    """A local Dask cluster: 2 worker processes of 1 thread each on 127.0.0.1, no dashboard, quiet logs."""
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:
        yield cluster
