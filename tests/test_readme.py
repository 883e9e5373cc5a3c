"""The README and the guides: their examples run, their links exist, the CLI reference is generated."""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "guide"
CLI_PAGE = ROOT / "docs" / "reference" / "cli.md"


def section(path: pathlib.Path, heading: str) -> str:
    """The text of ``path`` from ``heading`` to the next heading of the same or a higher level."""
    level = heading.split()[0]
    text = path.read_text(encoding="utf-8").split(heading + "\n", 1)[1]
    return re.split(rf"\n#{{1,{len(level)}}} ", "\n" + text, maxsplit=1)[0]


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_only_python_blocks_not_run_are_cluster_scripts():
    """A block with a title is a script for another machine (a cluster's login node), not run here."""
    titled = [
        (page.name, title)
        for page in sorted(GUIDE.glob("*.md"))
        for title in re.findall(r"```python (title=.*)\n", page.read_text(encoding="utf-8"))
    ]
    title = 'title="cluster.py (on the cluster\'s login node)"'  # tests/test_cluster_docs.py: --print
    assert titled == [("sweeps.md", title)]


def test_write_your_own_controller_example_runs():
    blocks = _python_blocks(section(GUIDE / "controller.md", "## Write your own controller"))
    assert len(blocks) == 2
    assert 25 <= len(blocks[0].strip().splitlines()) <= 45  # "about 30 lines"
    ns: dict = {}
    exec(compile(blocks[0] + blocks[1], "docs/guide/controller.md", "exec"), ns)
    result = ns["result"]
    assert result.status == "ok"
    assert abs(result.columns["z"][-1] - 7.0) < 0.05  # the 2 m step is reached
    assert "ctrl.e_z" in result.columns


def test_plant_example_runs():
    block = _python_blocks(section(GUIDE / "vehicle.md", "## Plants"))[0]
    exec(compile(block.replace("print(", "(lambda *a: a)("), "docs/guide/vehicle.md", "exec"), {})


def test_links_exist():
    readme = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#]+)\)", readme):
        if target.startswith("http"):
            continue
        assert (ROOT / target).exists(), target


def test_quick_start_commands_match_ci():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    test_cmd = 'python3 -m pip install ".[test]" && python3 -m pytest -n auto'
    assert test_cmd in readme and test_cmd in ci
    assert "python3 -m pip install . && auv run scenarios/paper_case1.toml" in readme


def _page_options(page: str) -> dict[str, set[str]]:
    """Verb -> the options its table in the command-line reference lists."""
    out = {}
    for part in page.split("\n## `auv ")[1:]:
        verb = part.split()[0]
        out[verb] = set(re.findall(r"`(-{1,2}[a-z][a-z0-9-]*)`", part.split("\n", 1)[1]))
    return out


def test_the_cli_reference_lists_every_option_of_every_verb():
    import click

    from auv_env import cli

    page = CLI_PAGE.read_text(encoding="utf-8")
    documented = _page_options(page)
    ctx = click.Context(cli.main)
    assert set(documented) == set(cli.COMMANDS)
    for verb in cli.COMMANDS:
        cmd = cli.main.get_command(ctx, verb)
        options = {o for p in cmd.params if isinstance(p, click.Option) for o in p.opts + p.secondary_opts}
        assert documented[verb] == options, verb
        assert f"\n## `auv {verb}" in page


def test_external_package_pyproject_is_complete():
    import tomllib

    text = section(GUIDE / "controller.md", "## Write your own controller")
    (block,) = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    data = tomllib.loads(block)
    assert data["build-system"]["build-backend"] and data["build-system"]["requires"]
    assert (
        data["project"]["name"]
        and data["project"]["version"]
        and "auv-testbed" in data["project"]["dependencies"]
    )
    assert data["project"]["entry-points"]["auv_testbed.controllers"] == {
        "my_pitch_pd": "my_package.pitch_pd:PitchPd"
    }
    assert "src/my_package/pitch_pd.py" in text


def test_the_cli_reference_is_generated_from_the_cli():
    from auv_env.cli import docs as cli_docs

    assert cli_docs.page_path() == CLI_PAGE
    assert CLI_PAGE.read_text(encoding="utf-8") == cli_docs.render(), "run python -m auv_env.cli.docs --write"


def _readme_block(heading: str, lang: str = "python") -> str:
    (block,) = re.findall(rf"```{lang}\n(.*?)```", section(ROOT / "README.md", heading), flags=re.S)
    return block


def test_readme_controller_example_reaches_the_step():
    ns: dict = {}
    exec(compile(_readme_block("### Plug in a controller"), "README.md", "exec"), ns)
    result = ns["result"]
    assert result.status == "ok"
    assert abs(result.columns["z"][-1] - 7.0) < 0.05  # the 2 m step is reached
    assert abs(result.columns["ctrl.e_z"][-1]) < 0.05


def test_readme_gymnasium_example_steps_the_scenario():
    ns: dict = {}
    exec(compile(_readme_block("### Make a Gymnasium environment"), "README.md", "exec"), ns)
    assert ns["obs"].shape == (16,)
    # the return is minus the integral of the squared depth error (default weights: depth 1)
    assert ns["reward"] == ns["info"]["reward_parts"]["depth"] <= 0.0


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory) -> pathlib.Path:
    """The README's sweep command, run (12 s runs, one worker) into a temporary runs/ folder."""
    import subprocess
    import sys

    (command,) = [
        ln.split("#")[0].strip()
        for ln in _readme_block("### Run a sweep and load its results with pandas", "sh").splitlines()
        if ln.strip()
    ]
    assert command == "auv sweep scenarios/gain_sweep_atsmc.toml"
    out = tmp_path_factory.mktemp("sweep") / "runs" / "gain_sweep_atsmc"
    args = [*command.split()[1:], "--out", str(out), "--workers", "1", "--set", "duration=12"]
    res = subprocess.run(
        [sys.executable, "-m", "auv_env.cli", *args], cwd=ROOT, capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    return out


def test_readme_sweep_and_pandas_example_reads_the_sweep(sweep_dir):
    ns: dict = {}
    block = _readme_block("### Run a sweep and load its results with pandas").replace(
        "print(", "(lambda *a: a)("
    )
    exec(compile(block.replace("runs/gain_sweep_atsmc", str(sweep_dir)), "README.md", "exec"), ns)
    summary, best = ns["summary"], ns["best"]
    assert len(summary) == 18  # noqa: PLR2004  (the 3 x 3 x 2 grid)
    assert best["rms_depth_error"] == summary.loc[summary["verdict"] == "controlled", "rms_depth_error"].min()
    assert ns["one"]["t"].iloc[-1] == pytest.approx(12.0, abs=0.011)  # one sample period short of it


GUIDES = sorted(GUIDE.glob("*.md"))


@pytest.mark.parametrize("page", GUIDES, ids=lambda p: p.name)
def test_every_python_block_of_every_guide_runs(page, sweep_dir, capsys):
    """The blocks of a page run in order in one namespace (a later block may use an earlier one's names)."""
    blocks = _python_blocks(page.read_text(encoding="utf-8"))
    ns: dict = {}
    for block in blocks:
        exec(
            compile(
                block.replace("runs/gain_sweep_atsmc", str(sweep_dir)), str(page.relative_to(ROOT)), "exec"
            ),
            ns,
        )
    if page.name == "sweeps.md":  # the sweep read back: one row per run of the 3 x 3 x 2 grid
        assert len(ns["summary"]) == 18 and len(ns["specs"]) == 16  # noqa: PLR2004


def test_the_sweeps_guide_table_expands_to_the_runs_it_states():
    from auv_env.scenario import expand
    from auv_env.scenario.load import loads_scenario

    text = section(GUIDE / "sweeps.md", "## Grids and Monte Carlo draws")
    (block,) = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert "to `scenarios/paper_case1.toml`, this table gives 3 x 2 grid points x 4 draws = 24 runs" in text
    base = (ROOT / "scenarios" / "paper_case1.toml").read_text(encoding="utf-8")
    specs = expand(loads_scenario(base + "\n" + block, str(ROOT / "scenarios" / "x.toml")))
    assert len(specs) == 24  # noqa: PLR2004
    k2 = [s.settings["controller"]["depth"]["k2"] for s in specs]
    # the same 4 draws at every one of the 6 grid points
    assert len(set(k2)) == 4 and all(k2.count(v) == 6 for v in k2) and all(0.9 <= v <= 3.6 for v in k2)  # noqa: PLR2004
