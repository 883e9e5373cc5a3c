"""The sweep index (DIR/index.jsonl): a resume reads one file, and still finds every damaged run.

A complete sweep resumes without opening a run folder; a run file deleted, truncated or rewritten
since is found by the stat check and recomputed; a same-size corruption that keeps the file's
modification time is found by ``verify=True`` (``auv sweep --verify``); an index cut short by a kill,
or missing, loses nothing (the folders are read and the index rebuilt).
"""

from __future__ import annotations

import json
import os
import pickle
import shutil

import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.runs import batch, outputs
from auv_env.runs import index as run_index
from auv_env.scenario import expand, loads_scenario

SWEEP = f"""\
name = "ix"
duration = 0.5

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"

[sweep.grid]
"controller.depth.k1" = [1.0, 1.1, 1.2, 1.3]
"""


@pytest.fixture()
def swept(tmp_path):
    specs = expand(loads_scenario(SWEEP, "ix.toml"))
    report = batch.run_many(specs, tmp_path, workers=1, progress=False)
    assert report.failed == 0 and report.skipped == 0
    return specs, tmp_path


def _lines(out):
    return (out / run_index.INDEX).read_text().splitlines()


def _no_folder_reads(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("a run folder was read")

    monkeypatch.setattr(outputs, "read_summary", refuse)
    monkeypatch.setattr(outputs, "verify_run", refuse)


def test_an_index_line_is_the_written_summarys_own_text(tmp_path):
    # write_run's summary carries its one-line JSON (the values as summary.json holds them): the index
    # stores that text as it is; a summary without it (read back from the folder) is encoded: one entry
    spec = expand(loads_scenario(SWEEP, "ix.toml"))[0]
    summary = {"run_id": spec.run_id, "status": "ok", "metrics": {"a": float("nan"), "b": float("inf")}}
    written = outputs.write_run(
        tmp_path / "w", spec.run_id, {**summary, "settings": spec.settings}, None, with_settings=False
    )
    assert written == {**summary, "metrics": {"a": None, "b": "inf"}, "files": {}}
    assert json.loads(written.text) == written
    read_back = outputs.read_summary(tmp_path / "w" / spec.run_id)
    assert read_back["settings"]["actuators"]["fin_rate"] == "inf"
    entries = []
    for folder, s in (("w", written), ("r", {k: v for k, v in read_back.items() if k != "settings"})):
        (tmp_path / folder / spec.run_id).mkdir(parents=True, exist_ok=True)
        (tmp_path / folder / spec.run_id / outputs.SUMMARY).write_bytes(
            (tmp_path / "w" / spec.run_id / outputs.SUMMARY).read_bytes()
        )
        idx = run_index.Index(tmp_path / folder)
        idx.add(s)
        idx.close()
        (line,) = _lines(tmp_path / folder)
        entries.append(json.loads(line))
    assert written.text in _lines(tmp_path / "w")[0]
    assert entries[0]["summary"] == entries[1]["summary"] == written
    # as a worker reports it to the sweep process: pickled with its text, a WrittenSummary again
    sent = pickle.loads(pickle.dumps(written, 5))
    assert type(sent) is outputs.WrittenSummary and sent == written and list(sent) == list(written)
    assert sent.text == written.text
    assert not hasattr(pickle.loads(pickle.dumps(outputs.WrittenSummary(summary))), "text")


def test_a_complete_sweep_resumes_from_the_index_alone(swept, monkeypatch):
    specs, out = swept
    lines = [json.loads(x) for x in _lines(out)]
    assert sorted(e["summary"]["run_id"] for e in lines) == sorted(s.run_id for s in specs)
    for e in lines:  # the summary as summary.json holds it, less its settings; stats of every file
        on_disk = json.loads((out / e["summary"]["run_id"] / outputs.SUMMARY).read_text())
        assert e["summary"] == {k: v for k, v in on_disk.items() if k != "settings"}
        assert sorted(e["stat"]) == [outputs.SUMMARY, outputs.TIMESERIES]
    _no_folder_reads(monkeypatch)
    again = batch.run_many(specs, out, workers=1, progress=False)
    assert again.skipped == len(specs) and again.damaged == []
    assert [s["metrics"] for s in again.summaries] == [e["summary"]["metrics"] for e in lines]
    assert len(_lines(out)) == len(specs)  # nothing appended, nothing rewritten


def test_a_fresh_sweep_reads_no_run_folder(tmp_path, monkeypatch):
    # the output folder is listed once: a run whose folder is not there is not looked for
    specs = expand(loads_scenario(SWEEP, "ix.toml"))
    _no_folder_reads(monkeypatch)
    report = batch.run_many(specs, tmp_path / "new", workers=1, progress=False)
    assert report.failed == 0 and report.skipped == 0 and report.damaged == []
    assert sorted(json.loads(x)["summary"]["run_id"] for x in _lines(tmp_path / "new")) == sorted(
        s.run_id for s in specs
    )


def test_a_removed_run_folder_is_run_again_and_not_counted_damaged(swept):
    specs, out = swept
    shutil.rmtree(out / specs[3].run_id)
    again = batch.run_many(specs, out, workers=1, progress=False)
    assert again.skipped == len(specs) - 1 and again.damaged == []
    assert outputs.verify_run(out / specs[3].run_id, outputs.read_summary(out / specs[3].run_id)) is None


def test_a_deleted_or_truncated_file_is_found_and_recomputed(swept):
    specs, out = swept
    (out / specs[0].run_id / outputs.TIMESERIES).unlink()
    with open(out / specs[1].run_id / outputs.TIMESERIES, "r+b") as f:
        f.truncate(100)
    before = outputs.read_summary(out / specs[2].run_id)
    again = batch.run_many(specs, out, workers=1, progress=False)
    assert sorted(again.damaged) == sorted([specs[0].run_id, specs[1].run_id])
    assert again.skipped == len(specs) - 2
    for s in specs[:2]:
        assert outputs.verify_run(out / s.run_id, outputs.read_summary(out / s.run_id)) is None
    assert outputs.read_summary(out / specs[2].run_id) == before
    # the two new entries replace the old ones: the index is rewritten with one line per run
    assert len(_lines(out)) == len(specs)


def test_a_same_size_corruption_is_found_by_verify(swept):
    specs, out = swept
    path = out / specs[0].run_id / outputs.TIMESERIES
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))  # same size, same modification time
    trusted = batch.run_many(specs, out, workers=1, progress=False)
    assert trusted.skipped == len(specs)  # the stat check cannot see it
    checked = batch.run_many(specs, out, workers=1, progress=False, verify=True)
    assert checked.damaged == [specs[0].run_id] and checked.skipped == len(specs) - 1
    assert outputs.verify_run(path.parent, outputs.read_summary(path.parent)) is None


def test_an_index_cut_short_or_missing_loses_nothing(swept, monkeypatch):
    specs, out = swept
    text = (out / run_index.INDEX).read_bytes()
    (out / run_index.INDEX).write_bytes(text[: len(text) - 40])  # the last line cut by a kill
    again = batch.run_many(specs, out, workers=1, progress=False)
    assert again.skipped == len(specs) and again.damaged == []
    assert len(_lines(out)) == len(specs)  # rebuilt: every line whole
    assert all(json.loads(x) for x in _lines(out))
    (out / run_index.INDEX).unlink()
    again = batch.run_many(specs, out, workers=1, progress=False)
    assert again.skipped == len(specs)
    _no_folder_reads(monkeypatch)  # the folders were read once, and indexed
    assert batch.run_many(specs, out, workers=1, progress=False).skipped == len(specs)


def test_the_cli_verify_flag_checks_every_run(swept, tmp_path):
    from click.testing import CliRunner

    from auv_env.cli.app import main

    specs, out = swept
    path = out / specs[0].run_id / outputs.TIMESERIES
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    scn = tmp_path / "ix.toml"
    scn.write_text(SWEEP)
    args = ["sweep", str(scn), "-j", "1", "--out", str(out), "--no-progress"]
    res = CliRunner().invoke(main, [*args, "--verify"])
    assert res.exit_code == 0, res.output
    assert "note: 1 complete runs had damaged or missing files; recomputed" in res.output
    assert f"; 0 failed ({len(specs) - 1} already complete" in res.output


def test_a_full_disk_under_the_index_names_the_index_file(tmp_path):
    """A buffered write's ENOSPC has no file name; the index gives it its own, for the one-line error."""
    import errno

    class Full:
        def write(self, data):
            return len(data)

        def flush(self):
            raise OSError(errno.ENOSPC, "No space left on device")

        def fileno(self):
            raise AssertionError("not reached")

        def close(self):
            raise OSError(errno.ENOSPC, "No space left on device")

    idx = run_index.Index(tmp_path)
    idx._file = Full()  # noqa: SLF001
    with pytest.raises(OSError) as err:
        idx.close()
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(tmp_path / run_index.INDEX)
    assert idx._file is None  # noqa: SLF001 (closed, not retried)


def test_a_worker_reports_a_batchs_written_runs_in_one_message_before_done(tmp_path):
    # the worker protocol: the runs of a batch that end together come in one "results" message, in
    # the order they were written, each committed in its folder before the parent hears of it
    import multiprocessing

    specs = expand(loads_scenario(SWEEP, "ix.toml"))
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=batch._worker_main, args=(child, os.getpid(), str(tmp_path), "batch", False))
    proc.start()
    try:
        parent.send((specs, [60.0] * len(specs)))
        msgs = []
        while not msgs or msgs[-1] != ("done",):
            assert parent.poll(60), msgs
            msgs.append(parent.recv())
        parent.send(None)
    finally:
        proc.join(10)
        if proc.is_alive():
            proc.kill()
    kinds = [m[0] for m in msgs]
    assert kinds.count("results") == 1 and kinds[-2:] == ["results", "done"], kinds
    reported = msgs[-2][1]
    assert [rid for rid, _ in reported] == [s.run_id for s in specs]
    for rid, written in reported:
        on_disk = outputs.read_summary(outputs.run_dir(tmp_path, rid))  # less its settings
        assert "settings" in on_disk and written == {k: v for k, v in on_disk.items() if k != "settings"}
        assert written["status"] == "ok" and set(written["files"]) == {"timeseries.parquet"}


def test_the_progress_bar_counts_verdicts_as_runs_end():
    # kept as counts (a Counter), so a run's update does not recount every run before it
    from auv_env.task import verdict as verdict_lib

    bar = batch._Progress(10**5, 0, 0, enabled=False)
    for i in range(10**5):
        bar.update({"status": "ok", "verdict": verdict_lib.VERDICTS[i % 3]})
    assert dict(bar.verdicts) == {"controlled": 33334, "lost": 33333, "surfaced": 33333}
    assert bar.text() == "33334 controlled, 33333 lost, 33333 surfaced, 0 diverged; 0 failed"


def test_a_forked_worker_gets_its_batches_as_positions_in_the_specs_it_inherited(tmp_path):
    # the specs a forked worker started with are not pickled again: their positions are sent; a spec
    # that is not one of them (an equal copy) goes as itself; the worker runs what it is given
    import copy

    specs = expand(loads_scenario(SWEEP, "ix.toml"))
    positions = {id(s): i for i, s in enumerate(specs)}
    sent = []

    class Conn:
        def send(self, msg):
            sent.append(msg)

    w = object.__new__(batch._Worker)
    w.conn, w.positions = Conn(), positions
    w.assign(batch._Task([specs[2], specs[0]], alone=False), [1.0, 1.0])
    w.assign(batch._Task([copy.copy(specs[1])], alone=True), [1.0])
    (first, _), (second, _) = sent
    assert isinstance(first, batch._Known) and first.at == [2, 0]
    assert isinstance(second, list) and second[0].run_id == specs[1].run_id
    report = batch.run_many(specs, tmp_path, workers=2, progress=False)  # forked workers, positions
    assert report.failed == 0 and [s["run_id"] for s in report.summaries] == [s.run_id for s in specs]
