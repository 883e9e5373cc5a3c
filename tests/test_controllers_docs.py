"""docs/controllers.md: its code runs, and it documents every built-in setting with its default."""

import dataclasses
import pathlib
import re
import sys
import types

import pytest

from controllers import SettingsError
from controllers.registry import BUILTINS, default_registry

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "controllers.md"


def blocks():
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_write_your_own_example_works(monkeypatch):
    module = types.ModuleType("docs_controllers_example")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    code = blocks()
    assert len(code) == 3
    example = code[1].strip().splitlines()
    assert 25 <= len([ln for ln in example if ln.strip()]) <= 40  # "about 30 lines"
    for block in code:
        exec(compile(block, str(DOC), "exec"), module.__dict__)
    ns = module.__dict__
    result = ns["result"]
    assert result.status == "ok"
    assert ns["run"].status == "ok"
    assert ns["vehicle"].channels == {"delta_s", "delta_r", "thrust"}
    assert result.metrics["settling_time"] == pytest.approx(12.5, abs=0.5)
    assert abs(result.columns["z"][-1] - 7.0) < 1e-3
    with pytest.raises(
        SettingsError, match=r"PitchPdSettings\.kz = -1 is out of range: must be > 0 \[rad/m\]"
    ):
        ns["PitchPd"].from_params(kz=-1)


@pytest.mark.parametrize("cls", [default_registry().get(name) for name in BUILTINS], ids=lambda c: c.name)
def test_every_setting_is_documented_with_its_default(cls):
    text = DOC.read_text()
    section = text.split(f"### `{cls.name}`", 1)[1].split("\n### ", 1)[0]
    for f in dataclasses.fields(cls.settings_class):
        default = getattr(cls.settings_class(), f.name)
        assert f"| `{f.name}` | `{default!r}` |" in section, f.name
