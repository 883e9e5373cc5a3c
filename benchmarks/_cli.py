"""Command-line pieces shared by the benchmarks that run a scenario."""

from __future__ import annotations

import argparse


def scenario_parser(doc: str, default: str, what: str) -> argparse.ArgumentParser:
    """A parser with ``doc`` as its help, ``--scenario`` and the repeatable ``--set KEY=VALUE``.

    Args:
        doc: the benchmark's module docstring.
        default: the scenario file used without ``--scenario``.
        what: what ``--scenario`` names, for its help (e.g. ``"sweep scenario"``).
    """
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=default, help=f"{what} (default: %(default)s)")
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario override (repeatable)",
    )
    return ap
