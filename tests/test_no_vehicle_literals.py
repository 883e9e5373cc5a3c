"""No vehicle number is spelled as a literal in ``auv_env/``, ``controllers/`` or ``src/``.

The vehicle's numbers live in its model files (``models/remus100/remus100.xml``, each with its
source) and are read from there (``auv_env.core.vehicle``). This test takes every number of the default
vehicle's MJCF with at least three significant digits, those rounded to three and four, and the
numbers derived from them that the docs quote (nominal thrust, fin limit and its degrees, trim
speed, the reduced model's I_yy - M_qdot), and looks for them among the numeric literals of the
code: Python number tokens (docstrings and comments are text, not code) and the C plugin's numbers
outside comments and strings. The paper's own constant surge speed U_c = 1.54 m/s is not a vehicle
number; its one home is ``auv_env/core/paper_constants.py``.
"""

from __future__ import annotations

import io
import math
import pathlib
import re
import tokenize
import xml.etree.ElementTree as ET

from auv_env.core import paths
from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import load_vehicle

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDERS = ("auv_env", "controllers", "src")
_C_NUMBER = re.compile(r"(?<![\w.])(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _significant(x: float) -> int:
    return len(f"{abs(x):.12g}".split("e")[0].replace(".", "").strip("0"))


def _rounded(x: float, digits: int) -> float:
    return float(f"{x:.{digits}g}")


def vehicle_numbers() -> set[float]:
    """The default vehicle's numbers (absolute values) that no code may spell."""
    v = load_vehicle()
    raw = set()
    for el in ET.parse(v.mjcf).getroot().iter():
        for value in el.attrib.values():
            for tok in value.split():
                try:
                    x = abs(float(tok))
                except ValueError:
                    continue
                if math.isfinite(x) and _significant(x) >= 3:
                    raw.add(x)
    i_eff = v.params.inertia_origin[1] - v.params["M_qdot"]  # I_yy - M_qdot, the reduced model's I'
    raw |= {v.nominal_thrust, v.fin_limit, v.trim_speed, math.degrees(v.fin_limit), i_eff}
    out = set(raw)
    for x in raw:
        out |= {r for r in (_rounded(x, 3), _rounded(x, 4)) if _significant(r) >= 3}
    # the trim speed 1.5436 rounds to the paper's U_c = 1.54, which is the paper's, not the vehicle's
    out.discard(U_C)
    return out


def python_numbers(text: str) -> list[tuple[int, str]]:
    """(line, token) of every number literal of Python source."""
    toks = tokenize.generate_tokens(io.StringIO(text).readline)
    return [(t.start[0], t.string) for t in toks if t.type == tokenize.NUMBER]


def c_numbers(text: str) -> list[tuple[int, str]]:
    """(line, literal) of every number of C source outside comments and string literals."""
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        line = re.sub(r'"(?:\\.|[^"\\])*"', '""', re.sub(r"//.*", "", line))
        out += [(i, m.group(0)) for m in _C_NUMBER.finditer(line)]
    return out


def _value(literal: str) -> float | None:
    try:
        return abs(float(literal.replace("_", "").rstrip("fFuUlL")))
    except ValueError:
        return None  # hex, imaginary, ...


def literals(numbers: set[float]) -> list[str]:
    """``file:line: literal`` of each code literal equal to one of ``numbers``."""
    hits = []
    for folder in FOLDERS:
        for f in sorted((ROOT / folder).rglob("*")):
            if f.suffix == ".py":
                found = python_numbers(f.read_text(encoding="utf-8"))
            elif f.suffix in (".c", ".h"):
                found = c_numbers(f.read_text(encoding="utf-8"))
            else:
                continue
            hits += [f"{f.relative_to(ROOT)}:{i}: {s}" for i, s in found if _value(s) in numbers]
    return hits


def test_the_scanner_finds_a_vehicle_number_in_code_and_not_in_text():
    numbers = vehicle_numbers()
    assert {0.2374, 0.237, 3.86, 1.5436, 30.48, 299.0, 306.0, 8.33, 13.6} <= numbers
    assert U_C not in numbers
    py = 'x = 0.2374  # the fin limit 3.86\ny = "1.5436"\n"""30.48"""\nz = 1_000\n'
    assert [s for _, s in python_numbers(py) if _value(s) in numbers] == ["0.2374"]
    c = '/* 30.48 kg */ double m = 30.48; // 3.86\nprintf("%g 0.2374", 1.62e0);\n'
    assert [(i, s) for i, s in c_numbers(c) if _value(s) in numbers] == [(1, "30.48"), (2, "1.62e0")]


def test_no_vehicle_number_is_a_literal_in_the_code():
    assert paths.remus100_xml().is_file()
    assert literals(vehicle_numbers()) == []


def test_the_papers_surge_speed_has_one_home():
    hits = literals({U_C})
    assert [h.split(":")[0] for h in hits] == ["auv_env/core/paper_constants.py"], hits
