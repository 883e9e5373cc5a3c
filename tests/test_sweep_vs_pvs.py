"""benchmarks/sweep_vs_pvs.py: the scenario copy it times; benchmarks/sweep_instructions.py: its counts."""

from __future__ import annotations

import pathlib

import pytest

from auv_env.scenario import expand, load_scenario
from benchmarks.sweep_vs_pvs import scenario_copy

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_copy_has_the_runs_asked_for_and_the_same_first_draws(tmp_path):
    src = ROOT / "scenarios" / "monte_carlo_disturbance.toml"
    copy, duration = scenario_copy(src, 64, tmp_path)
    assert duration == 100.0
    ours, theirs = expand(load_scenario(str(copy))), expand(load_scenario(str(src)))
    assert len(ours) == 64 and len(theirs) == 16
    assert [s.run_id for s in ours[:16]] == [s.run_id for s in theirs]  # the same draws, then more


def test_a_scenario_without_a_sweep_is_refused_by_name(tmp_path):
    src = tmp_path / "one.toml"
    src.write_text('name = "one"\nduration = 5.0\n')
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(SystemExit, match="one.toml: no \\[sweep\\] runs = N line to change"):
        scenario_copy(src, 8, out)


def test_the_instruction_count_sums_every_process_and_names_a_file_without_totals(tmp_path):
    from benchmarks.sweep_instructions import total_instructions

    (tmp_path / "cg.101").write_text("events: Ir\nfn=main\n5 10\ntotals: 1234\n")
    (tmp_path / "cg.102").write_text("events: Ir\nsummary: 66\n")
    (tmp_path / "other.txt").write_text("totals: 1000000\n")  # not a callgrind output file: not counted
    assert total_instructions(tmp_path) == 1300
    (tmp_path / "cg.103").write_text("events: Ir\n")  # a process cut short writes no totals
    with pytest.raises(SystemExit, match="cg.103: no totals line"):
        total_instructions(tmp_path)
