"""The README: its controller example is the tested one, and it links what exists."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_write_your_own_controller_example_runs():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("### Write your own controller")[1].split("## The paper reproduced")[0]
    blocks = _python_blocks(section)
    assert len(blocks) == 2
    assert 25 <= len(blocks[0].strip().splitlines()) <= 45  # "about 30 lines"
    ns: dict = {}
    exec(compile(blocks[0] + blocks[1], "README.md", "exec"), ns)
    result = ns["result"]
    assert result.status == "ok"
    assert abs(result.columns["z"][-1] - 7.0) < 0.05  # the 2 m step is reached
    assert "ctrl.e_z" in result.columns


def test_plant_example_runs():
    readme = (ROOT / "README.md").read_text()
    block = _python_blocks(readme.split("## Plants")[1].split("## Command line")[0])[0]
    exec(compile(block.replace("print(", "(lambda *a: a)("), "README.md", "exec"), {})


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


def _readme_options(readme: str) -> dict[str, set[str]]:
    """Verb -> the options its table in "Every option of every verb" lists."""
    section = readme.split("### Every option of every verb")[1].split("\n## ")[0]
    out = {}
    for part in section.split("#### `auv ")[1:]:
        verb = part.split()[0]
        out[verb] = set(re.findall(r"`(-{1,2}[a-z][a-z-]*)`", part.split("\n", 1)[1]))
    return out


def test_readme_lists_every_option_of_every_verb():
    import click

    from auv_env import cli

    readme = (ROOT / "README.md").read_text()
    documented = _readme_options(readme)
    ctx = click.Context(cli.main)
    assert set(documented) == set(cli.COMMANDS)
    for verb in cli.COMMANDS:
        cmd = cli.main.get_command(ctx, verb)
        options = {o for p in cmd.params if isinstance(p, click.Option) for o in p.opts + p.secondary_opts}
        assert documented[verb] == options, verb
        assert f"#### `auv {verb} " in readme


def test_external_package_pyproject_is_complete():
    import tomllib

    section = (ROOT / "README.md").read_text().split("### Write your own controller")[1].split("\n## ")[0]
    (block,) = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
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
    assert "src/my_package/pitch_pd.py" in section


def test_readme_option_tables_are_generated_from_the_cli():
    from auv_env.cli import docs as cli_docs

    readme = (ROOT / "README.md").read_text()
    assert cli_docs.rewrite(readme) == readme, "run python -m auv_env.cli.docs --write"
