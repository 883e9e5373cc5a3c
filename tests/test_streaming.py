"""Chunked results: metrics, verdicts, diagnostics and files from a run fed chunk by chunk.

The batch engine holds one chunk (``task.metrics.CHUNK`` control samples) of its runs' logs: every
quantity a summary holds is accumulated chunk by chunk, and the time series is written as row
groups. These tests check the accumulators against the definitions on analytic signals across
chunk boundaries, the chunked file against the whole table, every engine and batch size against
the one-run path bit for bit over runs of several chunks, and that a batch killed mid-way leaves
no partial run counted complete.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time
import types

import numpy as np
import pyarrow.parquet as pq
import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.loop import diagnostics, streaming
from auv_env.runs import engine, logged, outputs
from auv_env.scenario import expand, load_scenario, loads_scenario
from auv_env.sim import environment
from auv_env.task import metrics, verdict

ROOT = pathlib.Path(__file__).resolve().parents[1]
K = metrics.CHUNK
TIMING = ("wall_time_s", "real_time_factor")


def _columns(n, dt=0.01, z=None, delta=None):
    t = np.arange(n) * dt
    zeros = np.zeros(n)
    return {
        "t": t,
        "z": zeros.copy() if z is None else z,
        "z_ref": zeros.copy(),
        "delta_s": zeros.copy() if delta is None else delta,
        "delta_s_cmd": zeros.copy() if delta is None else delta.copy(),
        "d_out": zeros.copy(),
        "theta": zeros.copy(),
    }


def _fed(columns, sizes, fin_limit=None):
    """A MetricsStream fed the columns in chunks of the given sizes (cycled)."""
    s = metrics.MetricsStream(fin_limit)
    n, lo, i = len(columns["t"]), 0, 0
    while lo < n:
        hi = min(n, lo + sizes[i % len(sizes)])
        s.feed({k: v[lo:hi] for k, v in columns.items()})
        lo, i = hi, i + 1
    return s.result()


def test_a_sines_rms_over_whole_periods_is_its_amplitude_over_root_two():
    """Z - z_ref = A sin(2 pi t / 10 s) over 0 .. 200 s at 0.01 s: 20 chunks of 10 s each."""
    a, n = 0.3, 20000
    t = np.arange(n) * 0.01
    c = _columns(n, z=a * np.sin(2 * math.pi * t / 10.0))
    m = metrics.compute_metrics(c)
    # 19 whole periods over t >= 10 s, 2 over 20 <= t < 40 s, 14 over t >= 60 s
    for name in ("rms_depth_error", "rms_depth_error_disturbance", "rms_depth_error_late"):
        assert m[name] == pytest.approx(a / math.sqrt(2), rel=1e-12), name
    assert m["max_depth_error"] == pytest.approx(a, rel=1e-9)
    assert m["ise"] == pytest.approx(a * a / 2 * 200.0, rel=1e-12)
    # the same numbers fed in uneven chunks (the sums' last bits may differ, no more)
    for name, value in _fed(c, [1, 999, 1500, 37]).items():
        assert value == pytest.approx(m[name], rel=1e-14, nan_ok=True), name


@pytest.mark.parametrize("last_outside", [0, K - 2, K - 1, K, 2 * K + 17])
def test_a_steps_settling_time_across_chunk_boundaries(last_outside):
    """|err| >= 0.05 m up to sample L: settled at t[L + 1], wherever L falls in its chunk."""
    n = 3 * K
    z = np.zeros(n)
    z[: last_outside + 1] = 1.0
    c = _columns(n, z=z)
    assert metrics.compute_metrics(c)["settling_time"] == pytest.approx((last_outside + 1) * 0.01, abs=0)
    z[-1] = 0.06  # outside the band at the last sample: it never settled
    assert math.isnan(metrics.compute_metrics(c)["settling_time"])
    z[:] = 0.0  # never outside: settled from the start
    assert metrics.compute_metrics(c)["settling_time"] == 0.0


def test_saturation_chattering_and_effort_across_chunks():
    """A +-a square wave: total variation 2a per sample; saturated where the command exceeds the limit."""
    n, a, lim = 2 * K + 500, 0.1, 0.08
    delta = a * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    c = _columns(n, delta=delta)
    c["delta_s"] = np.clip(delta, -lim, lim)
    c["delta_s_cmd"] = delta
    m = metrics.compute_metrics(c, fin_limit=lim)
    assert m["saturation_fraction"] == 1.0
    assert m["chattering_index"] == pytest.approx(2 * lim * (n - 1) / ((n - 1) * 0.01), rel=1e-13)
    assert m["control_effort"] == pytest.approx(lim * lim * n * 0.01, rel=1e-13)
    assert m["max_abs_delta_s"] == lim
    c["delta_s"][: K + 3] = c["delta_s_cmd"][: K + 3] = 0.0  # unsaturated over the first K + 3 samples
    assert metrics.compute_metrics(c, fin_limit=lim)["saturation_fraction"] == (n - K - 3) / n


def test_float32_columns_meet_the_fin_limit_in_their_own_type():
    """A fin at float32(limit) is at the limit: compared in float32, as one number compares."""
    lim = 0.2374
    c = {k: v.astype(np.float32) for k, v in _columns(50).items()}
    c["delta_s"][:] = c["delta_s_cmd"][:] = np.float32(lim)
    assert float(np.float32(lim)) < lim * (1 - 1e-9)  # in float64 it would not be
    assert metrics.compute_metrics(c, fin_limit=lim)["saturation_fraction"] == 1.0
    assert metrics.saturation_fraction(c["delta_s_cmd"], c["delta_s"], lim) == 1.0


def test_a_run_within_one_chunk_keeps_the_array_definitions_bit_for_bit():
    """Up to CHUNK samples the sums are numpy's over the whole window, as they were defined."""
    rng = np.random.default_rng(3)
    n = K
    c = _columns(n, z=rng.standard_normal(n), delta=rng.standard_normal(n))
    c["ctrl.D_out_hat"] = rng.standard_normal(n)
    m = metrics.compute_metrics(c)
    e, t, ds = c["z"], c["t"], c["delta_s"]
    assert m["rms_depth_error"] == float(np.sqrt(np.mean(e[t >= 10.0] ** 2))) if n > 1000 else True
    assert m["iae"] == float(np.sum(np.abs(e)) * (t[1] - t[0]))
    assert m["ise"] == float(np.sum(e * e) * (t[1] - t[0]))
    assert m["chattering_index"] == float(np.sum(np.abs(np.diff(ds))) / (t[-1] - t[0]))
    assert m["disturbance_estimate_rms_error"] == float(
        np.sqrt(np.mean((c["ctrl.D_out_hat"] - c["d_out"]) ** 2))
    )


def test_nan_in_a_later_chunk_wins_as_numpys_max_says():
    n = 2 * K
    z = np.zeros(n)
    z[K + 5] = math.nan
    c = _columns(n, z=z)
    m = metrics.compute_metrics(c)
    assert math.isnan(m["max_depth_error"]) and math.isnan(m["rms_depth_error"])
    assert math.isnan(verdict.facts(c)["max_depth_error"])


def test_verdict_facts_and_events_fed_in_chunks_equal_the_whole_runs():
    n = 3 * K + 11
    rng = np.random.default_rng(5)
    c = _columns(n, z=rng.standard_normal(n))
    c["theta"] = rng.standard_normal(n)
    c[verdict.BROACHED] = (np.arange(n) > 2 * K + 3).astype(float)
    whole = verdict.facts(c)
    s = verdict.FactsStream()
    for lo in range(0, n, 700):
        s.feed({k: v[lo : lo + 700] for k, v in c.items()})
    assert s.result() == whole
    assert whole["first_broach"] == pytest.approx((2 * K + 4) * 0.01, abs=0)


def test_diagnostics_fed_in_chunks_equal_the_whole_runs_bit_for_bit():
    spec = expand(load_scenario(ROOT / "scenarios" / "paper_case1_6dof.toml", ["duration=25"]))[0]
    summary, columns = engine.simulate_one(spec)
    base = {k: v for k, v in columns.items() if not k.startswith("diag.")}
    stream = diagnostics.DiagnosticsStream(spec.settings)
    parts = [
        stream.add({k: v[lo : lo + K].copy() for k, v in base.items()}) for lo in range(0, len(base["t"]), K)
    ]
    assert len(parts) == 3
    for name in (k for k in columns if k.startswith("diag.")):
        assert np.array_equal(np.concatenate([p[name] for p in parts]), columns[name], equal_nan=True), name


@pytest.mark.parametrize(
    "logging",
    [
        {},
        {"every": 7, "dtype": "float32"},
        {"every": 1000},
        {"columns": ["state", "commands"], "every": 3},
    ],
)
def test_the_chunked_file_holds_the_whole_table(logging, tmp_path):
    n = 2 * logged.ROW_GROUP + 3 * K + 345
    rng = np.random.default_rng(0)
    names = ("z", "theta", "delta_s", "hydro.total.Z")
    cols = {"t": np.arange(n) * 0.01, **{name: rng.standard_normal(n) for name in names}}
    data = logged.encode(cols, "r-1", logging)
    f = pq.ParquetFile(io.BytesIO(data))
    whole = logged.table(cols, "r-1", logging)
    assert f.read().equals(whole)
    assert f.schema_arrow.metadata == whole.schema.metadata
    assert f.metadata.num_row_groups == math.ceil(whole.num_rows / logged.ROW_GROUP)
    assert f.read().column("run_id").type.value_type == "string"  # dictionary-encoded
    # fed chunk by chunk, straight or through a raw spool (as the batch engine does): the same bytes
    buf = io.BytesIO()
    w = logged.SeriesWriter(buf, list(cols), "r-1", logging)
    spool = logged.SeriesSpool(str(tmp_path / "raw"), list(cols), "r-1", logging)
    for lo in range(0, n, K):
        w.write({k: v[lo : lo + K] for k, v in cols.items()})
        spool.write({k: v[lo : lo + K] for k, v in cols.items()})
    w.close()
    assert buf.getvalue() == data
    series = spool.finish(str(tmp_path / "file"))
    assert series.read_bytes() == data
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("logging", [{}, {"every": 3, "dtype": "float32"}, {"columns": ["state"]}])
@pytest.mark.parametrize("n", [K - 300, 2 * K + 345])
def test_a_stacked_block_gives_the_bytes_of_the_joined_one(logging, n, tmp_path):
    """The batch engine's last chunk of a run: its columns and its diagnostics as two blocks."""
    rng = np.random.default_rng(4)
    names = ("z", "theta", "delta_s", "diag.w", "diag.aoa")
    cols = {"t": np.arange(n) * 0.01, **{name: rng.standard_normal(n) for name in names}}
    data = logged.encode(cols, "r-1", logging)
    logged.encode({k: v + 1.0 for k, v in cols.items()}, "r-1", logging)  # other bytes in the page buffers
    spool = logged.SeriesSpool(str(tmp_path / "raw"), list(cols), "r-1", logging)
    for lo in range(0, n, K):
        block = np.stack([v[lo : lo + K] for v in cols.values()])
        if lo + K >= n:  # the last chunk: the rows, then the diagnostics, not joined
            block = logged.Stacked((block[:4], block[4:]))
            assert block.shape == (6, n - lo) and np.array_equal(
                block.array(), np.stack([v[lo:] for v in cols.values()])
            )
        spool.write({k: v[lo : lo + K] for k, v in cols.items()}, block)
    assert spool.finish(str(tmp_path / "file")).read_bytes() == data
    assert list(tmp_path.iterdir()) == []


def _specs():
    """Runs of two and a half chunks: the sea, noise and sensors included."""
    specs = []
    for name, n in (
        ("monte_carlo_disturbance.toml", 2),
        ("sensors_realistic.toml", 1),
        ("waves_depth_hold.toml", 1),
    ):
        specs += expand(load_scenario(ROOT / "scenarios" / name, ["duration=25", "plant.timestep=0.01"]))[:n]
    text = (
        f'name = "r"\nduration = 25.0\n{REDUCED3_SINE_TRACKING}\n[noise]\nkind = "gaussian"\ndepth = 0.01\n'
    )
    text += '[controller.depth]\nname = "atsmc_ndo"\n'
    text += '[logging]\nevery = 7\ndtype = "float32"\n[sweep]\nruns = 2\n'
    return specs + expand(loads_scenario(text, "r.toml"))


def _summary(s):
    return {k: v for k, v in s.items() if k not in TIMING}


def _equal(a, b, path=""):
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            _equal(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == b or (math.isnan(a) and math.isnan(b)), (path, a, b)
    else:
        assert a == b, (path, a, b)


def test_every_engine_and_batch_size_gives_the_same_summaries_and_bytes(tmp_path):
    """One-run path, batch engine in memory, spooled in batches of 1, 2 and all: bit for bit."""
    specs = _specs()
    alone = {s.run_id: engine.simulate_one(s) for s in specs}
    files = {rid: logged.encode(c, rid, s["settings"]["logging"]) for rid, (s, c) in alone.items()}
    for size in (1, 2, len(specs)):
        spool = tmp_path / f"spool{size}"
        spool.mkdir()
        got = {}
        for lo in range(0, len(specs), size):
            engine.simulate_batch(
                specs[lo : lo + size],
                lambda spec, summary, cols: got.__setitem__(spec.run_id, (summary, cols)),
                min_batch=1,
                spool=spool,
            )
        for rid, (summary, series) in got.items():
            _equal(_summary(alone[rid][0]), _summary(summary))
            assert isinstance(series, logged.SeriesFile)
            assert series.read_bytes() == files[rid], rid
        assert list(spool.iterdir()) == []  # read and removed
    mem = {}
    engine.simulate_batch(specs, lambda spec, summary, cols: mem.__setitem__(spec.run_id, (summary, cols)))
    for rid, (summary, cols) in mem.items():
        _equal(_summary(alone[rid][0]), _summary(summary))
        assert list(cols) == list(alone[rid][1])
        for k, v in cols.items():
            assert np.array_equal(v, alone[rid][1][k], equal_nan=True), (rid, k)


def test_a_spooled_file_is_renamed_into_the_run_folder(tmp_path):
    spec = _specs()[-1]
    got = []
    engine.simulate_batch(
        [spec], lambda s, summary, cols: got.append((summary, cols)), min_batch=1, spool=tmp_path
    )
    summary, series = got[0]
    written = outputs.write_run(tmp_path / "out", spec.run_id, summary, series)
    assert not os.path.exists(series.path)
    folder = tmp_path / "out" / spec.run_id
    assert outputs.verify_run(folder, written) is None
    assert pq.read_table(folder / "timeseries.parquet").num_rows == math.ceil(2500 / 7)


def test_a_spooled_files_staging_folder_is_the_one_write_run_swaps_in(tmp_path):
    """Spooled into the output folder, the series goes straight into the run's staging folder.

    Its only file; write_run commits that folder as it is: no second folder, no rename of the file.
    """
    spec = _specs()[-1]
    got = []
    engine.simulate_batch(
        [spec], lambda s, summary, cols: got.append((summary, cols)), min_batch=1, spool=tmp_path
    )
    summary, series = got[0]
    assert series.folder == outputs.stage_folder(tmp_path, spec.run_id)
    assert series.path == os.path.join(series.folder, "timeseries.parquet")
    assert os.listdir(series.folder) == ["timeseries.parquet"]
    folder_inode, file_inode = os.stat(series.folder).st_ino, os.stat(series.path).st_ino
    written = outputs.write_run(tmp_path, spec.run_id, summary, series, sync=False)
    final = tmp_path / spec.run_id
    assert os.stat(final).st_ino == folder_inode
    assert os.stat(final / "timeseries.parquet").st_ino == file_inode
    assert sorted(os.listdir(final)) == ["summary.json", "timeseries.parquet"]
    assert outputs.verify_run(final, written) is None
    assert sorted(p.name for p in tmp_path.iterdir()) == [spec.run_id]  # nothing left beside it


def test_a_spooled_file_in_another_folder_is_moved_and_its_folder_removed(tmp_path):
    """A series in a staging folder that is not this run's is moved into a fresh one, its folder removed.

    (Another output folder's, as a Dask worker's spool.) read_bytes removes the folder with the file.
    """
    spec = _specs()[-1]
    got = []
    spool = tmp_path / "spool"
    spool.mkdir()
    engine.simulate_batch(
        [spec], lambda s, summary, cols: got.append((summary, cols)), min_batch=1, spool=spool
    )
    summary, series = got[0]
    data = pathlib.Path(series.path).read_bytes()
    written = outputs.write_run(tmp_path / "out", spec.run_id, summary, series, sync=False)
    assert list(spool.iterdir()) == []
    assert (tmp_path / "out" / spec.run_id / "timeseries.parquet").read_bytes() == data
    assert outputs.verify_run(tmp_path / "out" / spec.run_id, written) is None
    engine.simulate_batch(
        [spec], lambda s, summary, cols: got.append((summary, cols)), min_batch=1, spool=spool
    )
    assert got[-1][1].read_bytes() == data and list(spool.iterdir()) == []


def test_no_series_written_with_no_columns(tmp_path):
    spec = expand(loads_scenario(_specs_text(columns="[]"), "n.toml"))[0]
    got = []
    engine.simulate_batch(
        [spec], lambda s, summary, cols: got.append((summary, cols)), min_batch=1, spool=tmp_path
    )
    assert got[0][1] is None and list(tmp_path.iterdir()) == []
    assert got[0][0]["metrics"]["rms_depth_error"] > 0


def _specs_text(columns='["all"]', duration=35.0, runs=1):
    return (
        f'name = "n"\nduration = {duration}\n{REDUCED3_SINE_TRACKING}\n'
        f'[controller.depth]\nname = "atsmc_ndo"\n[logging]\ncolumns = {columns}\n[sweep]\nruns = {runs}\n'
    )


def test_a_killed_batch_leaves_no_partial_run_counted_complete(tmp_path):
    """SIGKILL while a batch's series are half written: nothing complete, the same command finishes."""
    scenario = tmp_path / "k.toml"
    scenario.write_text(_specs_text(duration=200.0, runs=3))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "auv_env.cli", "sweep", str(scenario), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:  # a row group of every run written
            spooled = list(out.glob(".*.raw.*.tmp")) if out.exists() else []
            if len(spooled) == 3 and all(p.stat().st_size > 0 for p in spooled):
                break
            time.sleep(0.01)
        assert proc.poll() is None, "the sweep ended before its series were half written"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert [d for d in out.iterdir() if (d / "summary.json").exists()] == []
    res = subprocess.run([*cmd, "--workers", "1"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("3 runs: ") and "; 0 failed" in res.stdout
    assert list(out.glob("**/*.tmp")) == []
    for d in (d for d in out.iterdir() if d.is_dir()):
        assert pq.read_table(d / "timeseries.parquet").num_rows == 20000


def test_the_memory_estimate_bounds_a_one_run_process(tmp_path):
    """A 6-DOF run of 300 s with its files, as ``auv run`` runs it: its peak RSS under ``log_bytes``."""
    code = (
        "import json, sys\n"
        "from auv_env.runs import batch\n"
        "from auv_env.scenario import cost, expand, load_scenario\n"
        "spec = expand(load_scenario(sys.argv[1], ['duration=300', 'plant.timestep=0.01']))[0]\n"
        "s = batch.execute(spec, sys.argv[2])\n"
        "hwm = [x for x in open('/proc/self/status') if x.startswith('VmHWM:')][0].split()[1]\n"
        "print(json.dumps([s['status'], cost.log_bytes(spec.settings)[0], int(hwm) * 1024]))\n"
    )
    scenario = str(ROOT / "scenarios" / "monte_carlo_disturbance.toml")
    res = subprocess.run(
        [sys.executable, "-c", code, scenario, str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    status, estimate, peak = json.loads(res.stdout.splitlines()[-1])
    assert status == "ok"
    assert peak < estimate < 3 * peak  # a bound, and not a vacuous one


def test_a_spooled_file_that_fails_to_be_written_leaves_no_staging_folder(tmp_path, monkeypatch):
    """The staging folder the series was being written into goes with the error."""
    spec = _specs()[-1]

    def broken(self, path, folder=None):
        with open(path, "wb") as f:
            f.write(b"PAR1 half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(logged.SeriesSpool, "finish", broken)
    sinks = engine._Sinks([engine._prepare(spec)], np.array([0.2374]), False, str(tmp_path))
    names = ("t", "z", "z_ref", "delta_s", "delta_s_cmd", "d_out", "theta")
    block = np.zeros((1, len(names), 3))
    block[0, 0] = np.arange(3) * 0.1
    sinks.take(np.array([0]), list(names), block)
    with pytest.raises(OSError, match="No space left"):
        sinks.finish(0)
    assert list(tmp_path.iterdir()) == []


def _batch_columns(n_runs, n, rng):
    """Random columns of ``n_runs`` runs of ``n`` rows each (what the streams read, the sea's included)."""
    names = (*streaming.CHECKED, "w_dot", "q_dot", "z_dot", "z_ref", "delta_s_cmd", "d_out")
    names += ("ctrl.depth.D_out_hat", "ctrl.depth.delta_s_unsat", *environment.COLUMNS)
    runs = []
    for _ in range(n_runs):
        c = {"t": np.arange(n) * 0.05}
        c.update({k: rng.standard_normal(n) * 0.2 for k in names})
        for k in environment.COLUMNS:
            c[k] = (rng.random(n) > 0.7).astype(float)
        c["delta_s_cmd"] = c["delta_s"] * (1 + (rng.random(n) > 0.8))  # saturated at some rows
        runs.append(c)
    return runs


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the inf pitch
def test_a_batchs_streams_give_each_run_the_numbers_of_its_own_columns_bit_for_bit():
    """(run, row) arrays of five runs: each run's metrics, facts, events, diagnostics and first NaN.

    The runs differ in fin limit (one unlimited), verdict start, a NaN at one row, their times
    (run 4's start later: its windows are its own); run 1 is dropped after its first chunk (fed
    no more, as the engine drops a failed run).
    """
    rng = np.random.default_rng(11)
    n = 2 * K + 300
    runs = _batch_columns(5, n, rng)
    runs[2]["z"][K + 40] = math.nan
    runs[3]["theta"][7] = math.inf
    runs[4]["t"] = runs[4]["t"] + 9.5
    runs[0]["z"][K + 500 :] = runs[0]["z_ref"][K + 500 :] + 0.01  # settles in its second chunk
    path = ROOT / "scenarios" / "monte_carlo_disturbance.toml"
    sets = [["actuators.fin_limit=0.15"], ["verdict.t_start=3"], ["actuators.fin_limit=inf"], [], []]
    settings = [expand(load_scenario(path, ["duration=1", *s]))[0].settings for s in sets]
    limits = [diagnostics.settings_fin_limit(s) for s in settings]
    streams = streaming.BatchStreams(settings, limits, diagnose=True)
    diag = [[] for _ in runs]
    for lo in range(0, n, K):
        at = np.array([0, 2, 3, 4] if lo else [0, 1, 2, 3, 4])
        chunk = {k: np.stack([runs[i][k][lo : lo + K] for i in at]) for k in runs[0]}
        got = streams.feed(chunk, at)
        for r, i in enumerate(at):
            diag[i].append({k: v[r] for k, v in got.items()})
    runs[1] = {k: v[:K] for k, v in runs[1].items()}
    for i, (c, s) in enumerate(zip(runs, settings, strict=True)):
        own = streams.run(i)
        want = {**metrics.compute_metrics(c, fin_limit=limits[i]), **environment.event_metrics(c)}
        _equal(want, own.result())
        got, e, t, ds = own.result(), c["z"] - c["z_ref"], c["t"], c["delta_s"]
        # and the definitions, computed here from the whole columns
        late = t >= 10.0
        _equal(got["max_depth_error"], float(np.max(np.abs(e[late]))) if late.any() else math.nan)
        assert got["max_abs_delta_s"] == np.max(np.abs(ds))
        _equal(got["settling_time"], metrics.settling_time(t, e))
        assert got["saturation_fraction"] == metrics.saturation_fraction(
            c["delta_s_cmd"], ds, limits[i], c["ctrl.depth.delta_s_unsat"]
        )
        assert got["chattering_index"] == pytest.approx(metrics.chattering_index(t, ds), rel=1e-14)
        _equal(verdict.facts(c, s), own.facts())
        assert own.first_nonfinite() == engine.first_nonfinite(c)
        whole = diagnostics.attach(types.SimpleNamespace(columns=dict(c)), s).columns
        for name in diag[i][0]:
            fed = np.concatenate([d[name] for d in diag[i]])
            assert np.array_equal(fed, whole[name], equal_nan=True), (i, name)
    assert streams.run(3).first_nonfinite() == ("theta", 7 * 0.05)
    assert math.isnan(streams.run(2).result()["max_depth_error"])
    assert streams.run(1).rows == K
    assert streams.run(0).result()["settling_time"] == (K + 500) * 0.05
