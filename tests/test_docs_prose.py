"""The user-facing markdown describes the product as it is: no commit hashes, no process words.

The README, every page under ``docs/``, ``scenarios/README.md`` and each model's README are scanned
(``CHANGELOG.md`` is the history and is not). A finding is reported as ``file:line: what``.
"""

from __future__ import annotations

import pathlib
import re
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

# a hex run of 7-40 characters with at least one letter a-f and one digit, standing alone: a git
# hash's look. A run id's digest (`paper_case1-0fe2b1308da8`: a hex run after a `-`) is an output
# the product prints, not a commit, and is left alone, as are runs inside longer identifiers.
HASH = re.compile(r"(?<![\w.\-/])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![\w\-])")

# words about how the docs or a number came about, rather than what the product is
PROCESS_WORDS = [
    r"\b(?:this|previous|earlier|last|next|first|second|third) round\b",
    r"\bround's\b",
    r"\bbranch point\b",
    r"\b(?:this|that|the|a|its|our|my) branch\b",
    r"\b(?:this|previous|earlier|last|next|new) generation\b",
    r"\bgeneration of the page\b",
    r"\bissue \d+\b",
    r"\bissue's\b",
    r"\b(?:this|the|that) issue\b",
    r"\bsession\b",
    r"\bhelpers?\b(?! (?:module|function|class))",
    r"\bload average\b",
    r"\bat load \d",
    r"\bunder load\b",
    r"\bquiet machine\b",
    r"\bshared with (?:\w+ )*other jobs\b",
    r"\bother (?:jobs|sessions) (?:shared|at work|sharing)\b",
    r"\b20\d\d-\d\d-\d\d\b",
    r"\bpreviously\b",
    r"\bno longer\b",
    r"\bbefore this\b",
    r"\bthe final code\b",
]
WORDS = re.compile("|".join(f"(?:{w})" for w in PROCESS_WORDS), re.I)


def user_facing_markdown() -> list[pathlib.Path]:
    """README.md, docs/**/*.md, scenarios/README.md and models/**/README.md."""
    files = [ROOT / "README.md", ROOT / "scenarios" / "README.md"]
    files += sorted((ROOT / "docs").rglob("*.md"))
    files += sorted((ROOT / "models").rglob("README.md"))
    return [f for f in files if f.exists()]


def findings(path: pathlib.Path) -> list[str]:
    """``file:line: ...`` for each commit-like hash and process word in ``path``."""
    out = []
    rel = path.relative_to(ROOT)
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        for m in HASH.finditer(line):
            out.append(f"{rel}:{n}: commit-like hash {m.group(0)!r}")
        for m in WORDS.finditer(line):
            out.append(f"{rel}:{n}: process word {m.group(0)!r}")
    return out


def test_the_scan_finds_hashes_and_process_words_and_spares_run_ids_and_numbers(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    page = tmp_path / "page.md"
    page.write_text(
        "run `paper_case1-0fe2b1308da8` at 0.15444956745375 m and 1e-15\n"
        "against 7decb0f's plugin, this round\n"
        "sha d2116cb4 under load on 2026-12-23; issue 15 asked\n"
        "the `0x7ff0` flag, 6.283185307179586 rad, SHA-256 digests\n",
        encoding="utf-8",
    )
    assert findings(page) == [
        "page.md:2: commit-like hash '7decb0f'",
        "page.md:2: process word 'this round'",
        "page.md:3: commit-like hash 'd2116cb4'",
        "page.md:3: process word 'under load'",
        "page.md:3: process word '2026-12-23'",
        "page.md:3: process word 'issue 15'",
    ]


@pytest.mark.parametrize("path", user_facing_markdown(), ids=lambda p: str(p.relative_to(ROOT)))
def test_user_facing_markdown_has_no_commit_hashes_or_process_words(path):
    found = findings(path)
    assert not found, "\n".join(found)
