"""A vehicle folder's scene compiled by MuJoCo once at validation, so that a model it refuses is one line.

A vehicle's files are checked by :mod:`auv_env.core.vehicle` as XML and numbers; what only the
compiler sees (a mesh, texture or height field file that does not exist where the including
scene's ``<compiler meshdir/assetdir>`` puts it, an element MuJoCo refuses) would surface as every
run failing at t = 0. :func:`compile_problem` compiles the vehicle's ``scene.xml`` exactly as MuJoCo
does (``MjModel.from_xml_path``, the hydrodynamics plugin registered) and turns its error into one
line naming the file, line and element. The answer is cached per folder and the modification times
of its files, so a sweep pays one compile (about 60 ms for the REMUS 100) however many runs it has.
"""

from __future__ import annotations

import functools
import pathlib
import re

import mujoco

from auv_env.core.plugin import load_plugin
from auv_env.core.vehicle import load_vehicle

_OPENING = re.compile(r"Error opening file '([^']*)'")
_FILE_ATTR = re.compile(r"""\bfile\s*=\s*(["'])(.*?)\1""")


def compile_problem(folder: str | pathlib.Path) -> str | None:
    """Why MuJoCo refuses the scene of the vehicle in ``folder``, in one line; None when it compiles.

    Args:
        folder: a vehicle folder (one :func:`auv_env.core.vehicle.load_vehicle` reads).
    """
    vehicle = load_vehicle(folder)
    files = tuple(dict.fromkeys([vehicle.scene, vehicle.mjcf]))
    stamps = []
    for p in (*files, *{f.parent for f in files}):  # a folder's time changes when a file is added
        try:
            stamps.append(p.stat().st_mtime_ns)
        except OSError:
            stamps.append(None)
    return _compiled(files, tuple(stamps))


@functools.lru_cache(maxsize=32)
def _compiled(files: tuple[pathlib.Path, ...], stamps: tuple) -> str | None:
    load_plugin()
    try:
        mujoco.MjModel.from_xml_path(str(files[0]))
    except ValueError as exc:
        return _one_line(str(exc), files)
    return None


def _one_line(error: str, files: tuple[pathlib.Path, ...]) -> str:
    """MuJoCo's compile error, naming the element whose file is missing when that is the error."""
    text = "; ".join(line.strip() for line in error.splitlines() if line.strip())
    text = text.removeprefix("Error: ")
    missing = _OPENING.search(text)
    if missing is not None:
        path = missing.group(1)
        for f in files:
            found = _element_naming(f, path)
            if found is not None:
                line, element = found
                return f"{f}:{line}: {element}: no such file {path}"
    return f"{files[0]}: MuJoCo cannot compile the vehicle's scene ({text})"


def _element_naming(f: pathlib.Path, path: str) -> tuple[int, str] | None:
    """(line, ``<tag name="..." file="...">``) of the element of ``f`` whose ``file`` resolves to ``path``."""
    try:
        text = f.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    want = pathlib.PurePath(path).parts
    for m in _FILE_ATTR.finditer(text):
        # the attribute's own parts, past any leading ".." or "." (MuJoCo's path is normalized)
        value = tuple(p for p in pathlib.PurePath(m.group(2)).parts if p not in ("..", "."))
        if not value or tuple(want[-len(value) :]) != value:
            continue
        start = text.rfind("<", 0, m.start())
        end = text.find(">", m.end())
        tag = re.match(r"<\s*([\w:-]+)", text[start:])
        name = re.search(r"""\bname\s*=\s*(["'])(.*?)\1""", text[start : end + 1])
        element = f"<{tag.group(1) if tag else '?'}"
        if name is not None:
            element += f' name="{name.group(2)}"'
        element += f' file="{m.group(2)}">'
        return text.count("\n", 0, start) + 1, element
    return None
