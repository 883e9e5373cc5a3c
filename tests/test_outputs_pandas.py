"""docs/outputs.md's pandas block runs on a real sweep folder and gives what it says."""

from __future__ import annotations

import pathlib
import re

from click.testing import CliRunner
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env import cli

ROOT = pathlib.Path(__file__).resolve().parents[1]

SWEEP = f"""\
name = "p"
duration = 11.0

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"

[sweep]
runs = 3

[sweep.random]
"reference.depth.amplitude" = {{ dist = "uniform", low = 0.5, high = 2.0 }}
"""


def test_the_pandas_block_loads_a_sweep_and_a_run_in_one_line_each(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(SWEEP)
    out = tmp_path / "runs" / "p"
    res = CliRunner().invoke(cli.main, ["sweep", str(p), "--out", str(out), "-j", "1", "--no-progress"])
    assert res.exit_code == 0, res.output
    text = (ROOT / "docs" / "outputs.md").read_text()
    block = re.findall(r"```python\n(.*?)```", text.split("## Loading results with pandas")[1], flags=re.S)[0]
    assert 'out = "runs/monte_carlo_disturbance"' in block
    ns: dict = {}
    code = block.replace('"runs/monte_carlo_disturbance"', repr(str(out))).replace(
        "print(", "(lambda *a: a)("
    )
    exec(compile(code, "docs/outputs.md", "exec"), ns)
    runs, ts = ns["runs"], ns["ts"]
    assert len(runs) == 3 and set(runs.verdict) <= {"controlled", "lost", "surfaced", "diverged"}
    assert {"run_id", "status", "reference.depth.amplitude", "rms_depth_error"} <= set(runs.columns)
    assert len(ts) == 1100 and abs(ts.t.iloc[-1] - 10.99) < 1e-9  # 11 s at the 0.01 s control period
    assert ns["worst"] == runs.run_id[runs.max_depth_error.idxmax()]
