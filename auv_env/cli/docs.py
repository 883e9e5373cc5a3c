"""The README's "Every option of every verb" section, generated from the CLI's own help.

``python -m auv_env.cli.docs --write`` rewrites that section of ``README.md`` from ``auv VERB
--help``; ``tests/test_readme.py`` checks that the two agree.
"""

from __future__ import annotations

import pathlib
import sys

import click

from auv_env.cli import app as cli

_HEAD = "### Every option of every verb"
_INTRO = (
    "Each verb also takes `-h`/`--help`; `auv --debug VERB ...` shows tracebacks for input errors.\n"
    "(`tests/test_readme.py` checks that these tables and `auv VERB --help` list the same options;\n"
    "`python -m auv_env.cli.docs --write` regenerates them.)\n"
)


def render() -> str:
    """The section's text (heading included), one table per verb in alphabetical order."""
    ctx = click.Context(cli.main, info_name="auv")
    parts = [_HEAD, "", _INTRO]
    for verb in sorted(cli.COMMANDS):
        cmd = cli.main.get_command(ctx, verb)
        sub = click.Context(cmd, info_name=verb, parent=ctx)
        args = " ".join(p.human_readable_name.upper() for p in cmd.params if isinstance(p, click.Argument))
        parts.append(f"#### `auv {verb} {args}`".rstrip())
        parts.append("")
        parts.append(cmd.get_short_help_str(limit=300))
        parts.append("")
        parts.append("| option | what |")
        parts.append("|---|---|")
        for p in cmd.params:
            if not isinstance(p, click.Option) or p.hidden:
                continue
            names = ", ".join(f"`{o}`" for o in p.opts + p.secondary_opts)
            record = p.get_help_record(sub)
            text = " ".join((record[1] if record else "").split()).replace("|", "\\|")
            parts.append(f"| {names} | {text} |")
        parts.append("")
    return "\n".join(parts)


def readme_path() -> pathlib.Path:
    """The repository's README.md."""
    return pathlib.Path(__file__).resolve().parents[2] / "README.md"


def rewrite(text: str) -> str:
    """``text`` (the README) with its section replaced by :func:`render`."""
    before, rest = text.split(_HEAD, 1)
    after = rest.split("\n## ", 1)[1]
    return before + render() + "\n## " + after


def main(argv: list[str] | None = None) -> int:
    """``--write``: rewrite README.md; otherwise print the section."""
    argv = sys.argv[1:] if argv is None else argv
    if "--write" in argv:
        p = readme_path()
        p.write_text(rewrite(p.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"wrote {p}")
    else:
        print(render())
    return 0


if __name__ == "__main__":
    sys.exit(main())
