"""The docs site: its API reference covers every public module, its nav every page, in three groups.

`mkdocs build --strict` (run by `.ci/run`) checks links, anchors and docstrings; these checks need
no mkdocs and keep the reference complete as modules are added.
"""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "reference" / "api"
LAYERS = ["core", "sim", "plants", "task", "loop", "scenario", "views", "runs", "envs", "analysis", "cli"]


def _public_modules(package: pathlib.Path, dotted: str) -> set[str]:
    return {f"{dotted}.{p.stem}" for p in package.glob("*.py") if not p.stem.startswith("_")}


def _documented(page: pathlib.Path) -> set[str]:
    return set(re.findall(r"^::: ([\w.]+)$", page.read_text(encoding="utf-8"), flags=re.M))


@pytest.mark.parametrize("layer", LAYERS)
def test_the_api_page_of_each_layer_documents_every_public_module(layer):
    page = API / f"{layer}.md"
    assert _documented(page) == _public_modules(ROOT / "auv_env" / layer, f"auv_env.{layer}"), (
        f"{page.relative_to(ROOT)}: add a '::: auv_env.{layer}.<module>' line per public module"
    )


def test_the_api_page_of_the_controllers_documents_every_public_module():
    assert _documented(API / "controllers.md") == _public_modules(ROOT / "controllers", "controllers")


def test_every_layer_and_package_has_an_api_page():
    assert {p.stem for p in API.glob("*.md")} == {*LAYERS, "controllers"}
    assert {p.name for p in (ROOT / "auv_env").iterdir() if (p / "__init__.py").exists()} == set(LAYERS)


def _nav_pages(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, list):
        return [p for item in node for p in _nav_pages(item)]
    if isinstance(node, dict):
        return [p for v in node.values() for p in _nav_pages(v)]
    return []


def test_the_nav_holds_every_page_once_grouped_as_guide_reference_results():
    yaml = pytest.importorskip("yaml")
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    assert config["strict"] is True and config["docs_dir"] == "docs"
    groups = [next(iter(item)) for item in config["nav"]]
    assert groups == ["Home", "Guide", "Reference", "Results"]
    pages = _nav_pages(config["nav"])
    assert len(pages) == len(set(pages))
    on_disk = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert set(pages) == on_disk
    guide = _nav_pages(config["nav"][1]["Guide"])
    for page in ["first_run", "controller", "vehicle", "sweeps", "learning"]:
        assert f"guide/{page}.md" in guide
