"""Sweep reports that read at 8, 64 and 1,000 runs: verdict colours, distributions, worst runs."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from auv_env.analysis import report
from auv_env.runs import outputs
from auv_env.task import verdict as verdict_lib

#: the drawn keys of a Monte Carlo like monte_carlo_disturbance's
DRAWN = (
    "disturbance.d_out.amplitudes[0]",
    "disturbance.d_out.amplitudes[1]",
    "disturbance.d_out.amplitudes[2]",
    "disturbance.d_out.phases[0]",
    "disturbance.d_out.phases[1]",
    "disturbance.d_out.phases[2]",
    "disturbance.current.ned[0]",
    "disturbance.current.ned[1]",
)


def synthetic_sweep(n: int, seed: int = 0) -> tuple[dict, list[str], list[dict]]:
    """Columns, swept keys and summaries of an n-run Monte Carlo (no time series: cheap at 1,000)."""
    rng = np.random.default_rng(seed)
    summaries = []
    for i in range(n):
        swept = {k: float(rng.uniform(0.0, 20.0)) for k in DRAWN}
        err = 0.3 * swept[DRAWN[0]] + float(rng.exponential(1.0))
        v = "controlled" if err < 5.0 else "lost"
        status = "ok"
        if i % 97 == 5:
            v, status = "diverged", "failed"
        metrics = (
            {}
            if status != "ok"
            else {
                "rms_depth_error": err / 3,
                "max_depth_error": err,
                "max_abs_delta_s": 0.2374,
                "saturation_fraction": float(rng.uniform()),
                "chattering_index": float(rng.uniform(0.02, 0.07)),
            }
        )
        summaries.append(
            {
                "run_id": f"mc-{i:012x}",
                "scenario": "mc",
                "status": status,
                "verdict": v,
                "error": None if status == "ok" else "reduced3: non-finite state",
                "seed": i,
                "metrics": metrics,
                "swept": swept,
                "settings": {"name": "mc", "duration": 100.0},
            }
        )
    return outputs.sweep_rows(summaries, list(DRAWN)), list(DRAWN), summaries


def _figures(n, tmp_path):
    cols, swept, summaries = synthetic_sweep(n)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "constrained_layout not applied" and any other plotting warning
        figs = report.sweep_figure_set(cols, swept, summaries, tmp_path)
        for name, fig in figs.items():
            fig.canvas.draw()
    return cols, figs


@pytest.mark.parametrize("n", [8, 64, 1000])
def test_monte_carlo_figures_keep_their_axes_wide_and_legends_small(n, tmp_path):
    cols, figs = _figures(n, tmp_path)
    assert {f"metrics_vs_{k.replace('.', '_').replace('[', '_').replace(']', '')}" for k in DRAWN} <= set(
        figs
    )
    assert {"metric_distributions", "verdict_counts"} <= set(figs)
    for name, fig in figs.items():
        width = fig.get_size_inches()[0] * fig.dpi
        for ax in fig.axes:
            share = ax.get_position().width
            assert share > 0.6, (n, name, share)  # the 9-inch figure's axes span most of its width
        for legend in [ax.get_legend() for ax in fig.axes] + list(fig.legends):
            if legend is None:
                continue
            texts = [t.get_text() for t in legend.get_texts()]
            # a legend of the verdicts (and the verdict limit) only, with counts; no per-run entries
            assert all(t.split(" (")[0] in verdict_lib.VERDICTS for t in texts if "lost beyond" not in t)
            box = legend.get_window_extent()
            assert box.width < 0.6 * width, (name, box.width, width)
    vs = figs["metrics_vs_disturbance_d_out_amplitudes_0"]
    counts = {v: list(cols["verdict"]).count(v) for v in verdict_lib.VERDICTS}
    texts = [t.get_text() for t in vs.legends[0].get_texts()]
    assert texts == [f"{v} ({c})" for v, c in counts.items() if c], texts


def test_verdict_counts_figure_counts_every_verdict(tmp_path):
    cols, figs = _figures(64, tmp_path)
    ax = figs["verdict_counts"].axes[0]
    widths = [p.get_width() for p in ax.patches]
    assert widths == [list(cols["verdict"]).count(v) for v in ("controlled", "lost", "surfaced", "diverged")]
    assert sum(widths) == 64


def test_histograms_hold_every_run_with_a_value(tmp_path):
    cols, figs = _figures(64, tmp_path)
    ax = figs["metric_distributions"].axes[1]  # max_depth_error
    total = sum(p.get_height() for p in ax.patches)
    finite = np.isfinite(np.asarray(cols["max_depth_error"], dtype=float))
    assert total == finite.sum() == 64 - 1  # run 5 diverged: no value
    assert "(1 runs without a value)" in ax.get_xlabel()


def test_worst_runs_diverged_first_then_by_max_depth_error():
    cols, _, _ = synthetic_sweep(64)
    worst = report.worst_runs(cols, 5)
    assert cols["verdict"][worst[0]] == "diverged"
    rest = [cols["max_depth_error"][i] for i in worst[1:]]
    finite = sorted((v for v in cols["max_depth_error"] if math.isfinite(v)), reverse=True)
    assert rest == finite[:4]


def test_sweep_report_names_the_worst_runs_with_the_command_that_opens_each(tmp_path):
    cols, swept, summaries = synthetic_sweep(8)
    given = {"sweep.runs": "--runs 8 (the file has 16)"}
    for s in summaries:
        (tmp_path / s["run_id"]).mkdir()
        (tmp_path / s["run_id"] / "summary.json").write_text(json.dumps({**s, "overrides": given}))
    md = report.write_report(tmp_path).read_text()
    said = (
        "Overridden on the command line (the description above is the file's): `--runs 8 (the file has 16)`."
    )
    assert said in md
    worst = report.worst_runs(cols, 5)
    for i in worst:
        rid = cols["run_id"][i]
        assert f"`auv report {tmp_path / rid}` |" in md
    counts = {v: list(cols["verdict"]).count(v) for v in verdict_lib.VERDICTS}
    assert f"Results in `{tmp_path}`. 8 runs: {counts['controlled']} controlled, {counts['lost']} lost" in md
