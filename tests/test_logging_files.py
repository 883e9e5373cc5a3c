"""What a run's time-series file holds: run_id first, the logged sets, every N-th sample, float32.

A sweep's files read as one table keyed by run_id (pyarrow, pandas, and Polars and DuckDB where
installed); ``logging.every``, ``logging.columns`` and ``logging.dtype`` shape the file and nothing
else: the metrics, verdict and summaries are those of the full-rate signals, bit for bit, on the
one-run path, the batch engine and a Dask worker's bytes alike.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads
import pyarrow.parquet as pq
import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.core import columns
from auv_env.runs import batch, logged, outputs
from auv_env.scenario import ScenarioError, expand, load, loads_scenario, sweep

SWEEP = f"""\
name = "lg"
duration = 2.0

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"

[sweep.grid]
"controller.depth.k1" = [1.0, 1.2, 1.4]
"""


def specs_of(*overrides: str):
    return expand(loads_scenario(SWEEP, "lg.toml", list(overrides)))


def _strip(summary):
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "real_time_factor", "files")}


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The sweep with every column at every sample (the default), on the batch engine."""
    out = tmp_path_factory.mktemp("full")
    specs = specs_of()
    report = batch.run_many(specs, out, workers=1, progress=False)
    assert report.failed == 0
    outputs.write_sweep_summary(out, report.summaries, ["controller.depth.k1"])
    return out, specs


def test_every_file_starts_with_its_run_id_dictionary_encoded(full):
    out, specs = full
    for spec in specs:
        table = pq.read_table(out / spec.run_id / outputs.TIMESERIES)
        assert table.column_names[0] == "run_id"
        assert table.schema.field("run_id").type == pa.dictionary(pa.int32(), pa.string())
        ids = table.column("run_id").combine_chunks()
        assert ids.dictionary.to_pylist() == [spec.run_id]  # one entry, an index per row
        assert set(ids.indices.to_pylist()) == {0} and len(ids) == table.num_rows == 200
        # the readers' dict of columns leaves the key out and keeps every float column
        assert "run_id" not in outputs.read_timeseries(out / spec.run_id)
        assert table.schema.metadata[b"run_id"] == spec.run_id.encode()


def test_a_sweeps_files_are_one_table(full):
    out, specs = full
    files = sorted(str(p) for p in out.glob(f"*/{outputs.TIMESERIES}"))
    assert len(files) == len(specs)
    one = pads.dataset(files, format="parquet").to_table()
    assert one.num_rows == 200 * len(specs)
    pd = pytest.importorskip("pandas")
    df = pd.read_parquet(files)
    assert sorted(df["run_id"].unique()) == sorted(s.run_id for s in specs)
    summary = pd.read_parquet(out / outputs.SWEEP_SUMMARY)
    joined = df.groupby("run_id", observed=True)["z"].max().rename("z_max").reset_index()
    joined = joined.merge(summary[["run_id", "controller.depth.k1"]], on="run_id")
    assert len(joined) == len(specs)
    for spec in specs:  # every run's rows are its own file's, value for value
        mine = df[df["run_id"] == spec.run_id]
        assert np.array_equal(mine["z"].to_numpy(), outputs.read_timeseries(out / spec.run_id)["z"])
        k1 = joined.loc[joined["run_id"] == spec.run_id, "controller.depth.k1"].item()
        assert k1 == spec.swept["controller.depth.k1"]


def test_polars_and_duckdb_read_the_sweep_by_glob(full):
    out, specs = full
    pattern = str(out / "*" / outputs.TIMESERIES)
    pl = pytest.importorskip("polars")
    got = pl.scan_parquet(pattern).group_by("run_id").agg(pl.len()).collect()
    assert sorted(got["run_id"].to_list()) == sorted(s.run_id for s in specs)
    assert set(got["len"].to_list()) == {200}
    duckdb = pytest.importorskip("duckdb")
    rows = duckdb.sql(f"SELECT run_id, count(*) FROM '{pattern}' GROUP BY run_id").fetchall()
    assert sorted(rows) == sorted((s.run_id, 200) for s in specs)


@pytest.mark.parametrize("engine", ["batch", "pool"])
def test_every_columns_and_dtype_shape_only_the_file(full, tmp_path, engine):
    out_full, specs_full = full
    over = ('logging.columns=["state","references"]', "logging.every=10", "logging.dtype=float32")
    specs = specs_of(*over)
    report = batch.run_many(specs, tmp_path, workers=1, progress=False, engine=engine)
    assert report.failed == 0
    for spec, ref in zip(specs, specs_full, strict=True):
        assert spec.run_id != ref.run_id  # the file differs, so does the id
        a = outputs.read_summary(tmp_path / spec.run_id)
        b = outputs.read_summary(out_full / ref.run_id)
        assert a["metrics"] == b["metrics"] and a["verdict"] == b["verdict"]  # from full-rate signals
        table = pq.read_table(tmp_path / spec.run_id / outputs.TIMESERIES)
        want = [c.name for c in columns.BASE if columns.log_set(c.name) in (None, "state", "references")]
        assert table.column_names == ["run_id", *want]
        assert table.num_rows == 20  # rows 0, 10, ..., 190 of 200
        assert all(table.schema.field(n).type == pa.float32() for n in want)
        mine = outputs.read_timeseries(tmp_path / spec.run_id)
        theirs = outputs.read_timeseries(out_full / ref.run_id)
        for name in want:  # every 10th full-rate sample, rounded to float32
            assert np.array_equal(mine[name], theirs[name][::10].astype(np.float32)), name
        assert mine["t"].tolist() == pytest.approx(np.arange(20) * 0.1, abs=1e-6)


def test_no_columns_means_the_summary_only(full, tmp_path):
    out_full, specs_full = full
    specs = specs_of("logging.columns=[]")
    batch.run_many(specs, tmp_path, workers=1, progress=False)
    for spec, ref in zip(specs, specs_full, strict=True):
        assert sorted(p.name for p in (tmp_path / spec.run_id).iterdir()) == [outputs.SUMMARY]
        s = outputs.read_summary(tmp_path / spec.run_id)
        assert s["timeseries"] is None and list(s["files"]) == []
        assert s["metrics"] == outputs.read_summary(out_full / ref.run_id)["metrics"]


def test_a_dask_workers_bytes_are_the_local_file(tmp_path):
    """execute_remote encodes with the run's logging settings: byte for byte the local file."""
    [spec] = specs_of('logging.columns=["commands"]', "logging.every=3", "logging.dtype=float32")[:1]
    local = batch.execute(spec, str(tmp_path / "local"))
    [(rid, summary, data)] = batch.execute_remote([spec])
    remote = outputs.write_run(tmp_path / "remote", rid, summary, None, timeseries_bytes=data)
    a = (tmp_path / "local" / rid / outputs.TIMESERIES).read_bytes()
    assert a == (tmp_path / "remote" / rid / outputs.TIMESERIES).read_bytes()
    assert local["files"] == remote["files"]
    names = pq.read_table(tmp_path / "local" / rid / outputs.TIMESERIES).column_names
    assert names == [
        "run_id",
        "t",
        "delta_s",
        "delta_r",
        "thrust",
        "delta_s_cmd",
        "delta_r_cmd",
        "thrust_cmd",
    ]


def test_the_defaults_keep_the_run_ids():
    """At their defaults the new keys are left out of the hash: the ids runs had before them."""
    spec = specs_of()[0]
    settings = json.loads(json.dumps(spec.settings))
    assert settings["logging"]["every"] == 1 and settings["logging"]["columns"] == ["all"]
    bare = {**settings, "logging": {k: settings["logging"][k] for k in ("hydro", "timeseries", "rerun")}}
    bare["logging"].update({k: settings["logging"][k] for k in ("camera_rate", "camera_size")})
    assert sweep.run_id(bare) == spec.run_id
    assert sweep.run_id({**settings, "logging": {**settings["logging"], "every": 2}}) != spec.run_id


def test_file_names_keep_t_and_the_named_sets():
    names = ["t", "z", "z_ref", "delta_s", "ctrl.S1", "hydro.drag.X", "env.eta", "diag.w", "own.thing"]
    assert logged.file_names(names, ["all"]) == names
    assert logged.file_names(names, ["controller", "diag"]) == ["t", "ctrl.S1", "diag.w"]
    assert logged.file_names(names, ["references", "hydro", "env"]) == [
        "t",
        "z_ref",
        "hydro.drag.X",
        "env.eta",
    ]
    assert not logged.writes_timeseries({"columns": []})
    assert not logged.writes_timeseries({"timeseries": False, "columns": ["all"]})
    assert logged.writes_timeseries(None)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("logging.every=0", "--set logging.every=0: logging.every = 0: out of range: must be >= 1"),
        (
            'logging.columns=["nope"]',
            '--set logging.columns=["nope"]: logging.columns = ["nope"]: element [0] = "nope": must be one '
            'of "all", "state", "commands", "references", "inputs", "controller", "hydro", "env", "diag"',
        ),
        (
            'logging.columns="state"',
            '--set logging.columns="state": logging.columns = "state": expected a list of strings, got a '
            'string; did you mean ["state"]?',
        ),
        (
            "logging.dtype=float16",
            '--set logging.dtype=float16: logging.dtype = "float16": must be one of "float64", "float32"',
        ),
    ],
)
def test_bad_logging_settings_are_refused_by_name(override, message):
    with pytest.raises(ScenarioError) as e:
        load.loads_scenario(SWEEP, "lg.toml", [override])
    assert message in str(e.value)


@pytest.mark.parametrize("logging", [None, {"every": 3, "dtype": "float32", "columns": ["state"]}])
def test_a_file_written_to_a_path_is_the_encoded_bytes_whatever_the_row_groups(tmp_path, logging):
    """A file written to a path is the bytes encode gives, for a second run too (the cached schema).

    SeriesWriter's buffered file, its schema cache and its Arrow arrays built from buffers change
    no byte, whatever the row groups.
    """
    rng = np.random.default_rng(4)
    rows = logged.ROW_GROUP * 3 + 17  # three whole row groups and a short one (every sample kept)
    cols = {"t": np.arange(rows) * 0.01, "z": rng.standard_normal(rows), "w": rng.standard_normal(rows)}
    for rid in ("run-a", "run-b"):
        path = tmp_path / f"{rid}.parquet"
        logged.write(cols, rid, logging, str(path))
        assert path.read_bytes() == logged.encode(cols, rid, logging)
        table = pq.read_table(path)
        assert table.schema.metadata[b"run_id"] == rid.encode()
        every = (logging or {}).get("every", 1)
        assert table.num_rows == len(range(0, rows, every))
        assert np.array_equal(
            table.column("t").to_numpy(), cols["t"][::every].astype(table.column("t").type.to_pandas_dtype())
        )
    assert pq.ParquetFile(tmp_path / "run-a.parquet").num_row_groups == (4 if logging is None else 2)


@pytest.mark.parametrize(
    "logging", [None, {"every": 3, "dtype": "float32", "columns": ["state"]}, {"columns": ["t", "diag"]}]
)
def test_a_spool_fed_blocks_writes_the_encoded_bytes(tmp_path, logging):
    """The batch engine's chunks as (column, row) blocks with diag.* columns added after: the same file."""
    rng = np.random.default_rng(5)
    names = ["t", "z", "theta", "delta_s"]
    rows = [1, logged.ROW_GROUP + 5, 7, 0, 30]  # chunks of a run, a row group crossed, an empty one
    full = {name: rng.standard_normal(sum(rows)) for name in names + ["diag.a", "diag.b"]}
    full["t"] = np.arange(sum(rows)) * 0.01
    for one_piece in (True, False):
        spool = logged.SeriesSpool(str(tmp_path / "raw"), [*names, "diag.a", "diag.b"], "r-1", logging)
        lo = 0
        for n in rows[:1] if one_piece else rows:
            n = sum(rows) if one_piece else n
            block = np.stack([full[k][lo : lo + n] for k in names])
            chunk = dict(zip(names, block))
            chunk.update({k: full[k][lo : lo + n] for k in ("diag.a", "diag.b")})  # added by the stream
            spool.write(chunk, block)
            lo += n
        got = spool.finish(str(tmp_path / "f.parquet"))
        assert pathlib.Path(got.path).read_bytes() == logged.encode(full, "r-1", logging), one_piece
        assert not (tmp_path / "raw").exists()
