"""Runs at scale and their files: the batch engine, supervised sweeps, the result folders.

* :mod:`~auv_env.runs.engine`: many runs of a scenario family advanced together.
* :mod:`~auv_env.runs.native_loop`: the engine's periods in C for the shipped classical autopilot.
* :mod:`~auv_env.runs.batch`: a sweep on supervised local workers or a Dask cluster, losing nothing.
* :mod:`~auv_env.runs.frozen_heap`: the sweep process's heap out of the collector while workers run.
* :mod:`~auv_env.runs.outputs`: ``timeseries.parquet``, ``summary.json``, ``summary.parquet``.
* :mod:`~auv_env.runs.index`: ``index.jsonl``, the complete runs a resume need not read again.
* :mod:`~auv_env.runs.logged`: what a ``timeseries.parquet`` keeps (run id, sets, every N-th row, dtype).
* :mod:`~auv_env.runs.parquet_file`: the Parquet encoder of that file's one shape.
* :mod:`~auv_env.runs.interrupts`: SIGTERM/SIGINT and a lost scheduler, as exceptions.
* :mod:`~auv_env.runs.isolated`: calls in a child process that is killed at its deadline (Dask batches).

Nothing is re-exported: :mod:`~auv_env.runs.outputs` is light and the command line reads it
without loading the engines.
"""
