"""Reading scenario files: TOML text or a file -> a validated, resolved :class:`Scenario`.

Everything is checked against :mod:`auv_env.scenario.schema` before anything runs (by
:mod:`auv_env.scenario.resolve`); a ``[sweep]`` table by :mod:`auv_env.scenario.sweep`. Every
problem is reported (all of them, one per line) in a :class:`ScenarioError` whose message names
where the value came from (the file, or ``--set``), the key path and the value.
"""

from __future__ import annotations

import difflib
import pathlib
import tomllib
from collections.abc import Iterable
from typing import Any

from auv_env.core import paths
from auv_env.scenario import sweep as sweep_lib
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.resolve import Scenario, apply_overrides, resolve

__all__ = ["Scenario", "decode_text", "find_scenario", "load_scenario", "loads_scenario"]


def find_scenario(value: str | pathlib.Path) -> pathlib.Path:
    """A scenario argument: a file path, or the name of a shipped scenario (``paper_case1``).

    A path that exists, or one with a folder part, is used as it is (a missing file is reported by
    the loader); a bare ``NAME`` or ``NAME.toml`` that does not exist here is looked up in the
    shipped ``scenarios/`` folder (`auv list scenarios` prints where it is).

    Raises:
        ScenarioError: a bare name that is neither a file here nor a shipped scenario (with the
            closest shipped names).
    """
    p = pathlib.Path(value)
    if p.exists() or p.parent != pathlib.Path("."):
        return p
    shipped = paths.scenarios_dir() / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
    if shipped.is_file():
        return shipped
    names = sorted(f.stem for f in paths.scenarios_dir().glob("*.toml"))
    close = difflib.get_close_matches(p.stem, names, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else f" (shipped: {', '.join(names)})"
    raise ScenarioError(f"{value}: no such scenario file, nor a shipped scenario of that name{hint}")


def loads_scenario(
    text: str, source: str = "<string>", overrides: Iterable[str] = (), default_name: str = "scenario"
) -> Scenario:
    """A scenario from TOML text (see :func:`load_scenario`)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from None
    except RecursionError:  # arrays or inline tables nested thousands deep
        raise ScenarioError(f"{source}: not a scenario: its arrays or tables are nested too deep") from None
    return _from_raw(raw, source, overrides, default_name)


def load_scenario(path: str | pathlib.Path, overrides: Iterable[str] = ()) -> Scenario:
    """Reads, validates and resolves a scenario file.

    Args:
        path: the TOML file.
        overrides: ``KEY=VALUE`` strings applied on top of the file, type-checked like it.

    Raises:
        ScenarioError: the file is missing or not TOML, or any key is unknown, of the wrong type,
            out of range or missing (every problem, one per line).
    """
    p = pathlib.Path(path)
    source = str(path)
    try:
        if p.exists() and not p.is_dir() and not p.is_file():  # reading a FIFO would block forever
            raise ScenarioError(f"{source}: not a regular file (a pipe, socket or device)")
        data = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such scenario file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{source}: is a folder, not a scenario file") from None
    except OSError as e:
        raise ScenarioError(f"{source}: cannot be read: {e.strerror}") from None
    return loads_scenario(decode_text(data, source), source, overrides, default_name=p.stem)


def decode_text(data: bytes, source: str) -> str:
    """A scenario file's text: UTF-8 (a leading byte-order mark allowed).

    Raises:
        ScenarioError: UTF-16/UTF-32 text, a binary file, or bytes that are not UTF-8 (one line).
    """
    for bom, name in (
        (b"\xff\xfe\x00\x00", "UTF-32"),
        (b"\x00\x00\xfe\xff", "UTF-32"),
        (b"\xff\xfe", "UTF-16"),
        (b"\xfe\xff", "UTF-16"),
    ):
        if data.startswith(bom):
            raise ScenarioError(f"{source}: the file is {name} text; scenario files are UTF-8 (TOML)")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if b"\x00" in data[:4096]:
        raise ScenarioError(f"{source}: a binary file (it holds NUL bytes), not a TOML scenario")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise ScenarioError(
            f"{source}: not UTF-8 text (byte 0x{data[e.start]:02x} at line {line}); scenario files "
            "are UTF-8 (TOML)"
        ) from None


def _from_raw(raw: dict[str, Any], source: str, overrides: Iterable[str], default_name: str) -> Scenario:
    origins: dict[str, str] = {}
    sweep = raw.pop("sweep", None)
    notes = apply_overrides(raw, overrides, origins)
    settings = resolve(raw, source, origins, default_name)
    if sweep is not None:
        sweep = sweep_lib.validate_sweep(sweep, raw, source)
    if not raw.get("name"):
        raw["name"] = settings["name"]
    return Scenario(source=source, settings=settings, sweep=sweep, raw=raw, origins=origins, notes=notes)
