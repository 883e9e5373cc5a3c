"""A scenario's settings tree: key paths, ``--set KEY=VALUE`` overrides, validation, resolution.

:mod:`auv_env.scenario.load` reads a file into it. Everything is checked against
:mod:`auv_env.scenario.schema` before anything runs. Every problem is reported (all of them, one per
line) in a :class:`ScenarioError` whose message names where the value came from (the file, or
``--set``), the key path and the value.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from auv_env.core.fields import Field, FieldError, Table, describe_type, format_value
from auv_env.core.settings import exact_key
from auv_env.core.vehicle import DEFAULT_VEHICLE
from auv_env.plants import kinds as plant_kinds
from auv_env.plants.base import whole_steps
from auv_env.scenario import controllers as ctl
from auv_env.scenario import cost, plant_checks, schema, timestep_default, vehicle_defaults, vehicle_model
from auv_env.scenario.errors import Problem, ScenarioError

_SEGMENT = re.compile(r"([A-Za-z0-9_]+)(?:\[(\d+)\])?")
SET_LABEL = "--set"


@dataclasses.dataclass(frozen=True)
class KeyPath:
    """A dotted key path, optionally ending in a list index (``disturbance.d_out.phases[2]``).

    Attributes:
        keys: the table keys, outermost first.
        index: the list index of the last key, or None.
    """

    keys: tuple[str, ...]
    index: int | None = None

    @classmethod
    def parse(cls, text: str) -> KeyPath:
        """Parses ``a.b.c`` or ``a.b.c[i]``.

        Raises:
            ValueError: not a key path (the message quotes it).
        """
        parts = text.split(".")
        keys: list[str] = []
        index = None
        for i, part in enumerate(parts):
            m = _SEGMENT.fullmatch(part)
            if not m or (m.group(2) is not None and i != len(parts) - 1):
                raise ValueError(f"'{text}' is not a key path (dotted keys, optionally ending in [index])")
            keys.append(m.group(1))
            if m.group(2) is not None:
                index = int(m.group(2))
        return cls(tuple(keys), index)

    def __str__(self) -> str:
        s = ".".join(self.keys)
        return s if self.index is None else f"{s}[{self.index}]"


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        source: where it was read from (the file path as given).
        settings: the resolved settings of one run: every key of the schema with its value
            (defaults filled in, ``--set`` overrides applied), without the sweep table.
        sweep: the sweep table as written (validated), or None for a single run.
        raw: the scenario as written plus overrides, without the sweep table (sweeps re-resolve
            it with their values applied).
        origins: key path -> where its value came from, for values not from the file.
        notes: what the user should be told (e.g. a ``--set`` that dropped keys of the file).
    """

    source: str
    settings: dict[str, Any]
    sweep: dict[str, Any] | None = None
    raw: dict[str, Any] = dataclasses.field(default_factory=dict)
    origins: dict[str, str] = dataclasses.field(default_factory=dict)
    notes: list[str] = dataclasses.field(default_factory=list)

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.settings["name"]

    def get(self, path: str) -> Any:
        """The resolved value at a dotted key path."""
        return get_path(self.settings, KeyPath.parse(path))


# ------------------------------------------------------------------------------------------
# paths in nested dicts


def get_path(data: Mapping[str, Any], path: KeyPath) -> Any:
    """The value at ``path`` in nested dicts (KeyError if absent)."""
    node: Any = data
    for k in path.keys:
        if not isinstance(node, Mapping) or k not in node:
            raise KeyError(str(path))
        node = node[k]
    if path.index is not None:
        node = node[path.index]
    return node


def _discriminator_changed(table: Table, node: dict[str, Any], key: str, value: Any) -> list[str]:
    """Drops the keys of ``node`` that the new variant ``value`` does not have; returns their names."""
    variants = table.get_variants(None, value)
    if value not in variants:
        return []
    keep = {f.name for f in table.fields_for(value)} | {c.name for c in table.children_for(value)}
    dropped = []
    for k in list(node):
        if k != key and k not in keep:
            del node[k]
            dropped.append(k)
    return dropped


def set_path(raw: dict[str, Any], path: KeyPath, value: Any, defaults_from: Table = schema.ROOT) -> list[str]:
    """Sets ``path`` in nested dicts, creating tables on the way.

    Setting a table's ``kind`` (or a controller's ``name``) to another variant drops the keys the
    new variant does not have, so ``--set reference.depth.kind=step`` does not leave the sine's
    keys behind. Setting a list element starts from the list in ``raw`` or the schema default.

    Returns:
        The key paths dropped that way (empty when none).
    """
    node = raw
    table: Table | None = defaults_from
    for k in path.keys[:-1]:
        nxt = node.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            node[k] = nxt
        node = nxt
        table = table.child(k) if table is not None else None
    last = path.keys[-1]
    if path.index is None:
        dropped: list[str] = []
        if table is not None and table.discriminator == last and node.get(last, None) != value:
            prefix = ".".join(path.keys[:-1])
            gone = _discriminator_changed(table, node, last, value)
            dropped = [f"{prefix}.{k}" if prefix else k for k in gone]
        node[last] = copy.deepcopy(value)
        return dropped
    current = node.get(last)
    if not isinstance(current, list):
        f = lookup_field(str(KeyPath(path.keys)), raw)
        current = list(f.default) if isinstance(f.default, list) else []
        node[last] = current
    if path.index >= len(current):
        raise ValueError(f"index [{path.index}] is past the end of the {len(current)}-element list")
    current[path.index] = value
    return []


def variant_of(table: Table, node: Any) -> str | None:
    """The variant ``node`` (a raw table of ``table``) asks for: its variant key, else the default."""
    if table.discriminator is None:
        return None
    f = table.field(table.discriminator)
    if isinstance(node, Mapping) and table.discriminator in node:
        return node[table.discriminator]
    return None if f is None or f.required else f.default


def lookup_field(path: str, raw: Mapping[str, Any] | None, memo: dict[Any, Any] | None = None) -> Field:
    """The field at a key path (the element field for ``key[i]``).

    With ``raw`` the variants are those selected in it; without, any variant's key is found.

    Raises:
        KeyError: no such key; the message names the path and holds a did-you-mean.
    """
    kp = KeyPath.parse(path)
    table: Table = schema.ROOT
    node: Any = raw
    for depth, k in enumerate(kp.keys):
        last = depth == len(kp.keys) - 1
        variant = variant_of(table, node) if raw is not None else None
        if raw is not None:
            fields = table.fields_for(variant, memo)
            children = table.children_for(variant)
        else:
            fields = table.fields + tuple(f for v in table.get_variants(memo).values() for f in v.fields)
            children = table.children
        if table.mapping:
            if not last:
                raise KeyError(f"unknown key '{path}'")
            keys = schema.overridable_keys()
            if k not in keys:
                raise KeyError(f"unknown key '{path}'{schema.suggestion_text(k, keys)}")
            return Field(k, keys[k], None)
        for f in fields:
            if f.name == k:
                if not last:
                    raise KeyError(
                        f"unknown key '{path}' ('{'.'.join(kp.keys[: depth + 1])}' is not a table)"
                    )
                if kp.index is not None:
                    if not f.is_list:
                        raise KeyError(f"'{'.'.join(kp.keys)}' is not a list; it cannot take an index")
                    return f.element()
                return f
        child = next((c for c in children if c.name == k), None)
        if child is None:
            prefix = ".".join(kp.keys[:depth])
            names = [f.name for f in fields] + [c.name for c in children]
            full = [f"{prefix}.{n}" if prefix else n for n in names]
            here = f"{prefix}.{k}" if prefix else k
            raise KeyError(f"unknown key '{path}'{schema.suggestion_text(here, full)}")
        if last:
            raise KeyError(f"'{path}' is a table, not a key")
        table = child
        node = node.get(k) if isinstance(node, Mapping) else None
    raise KeyError(f"unknown key '{path}'")


# ------------------------------------------------------------------------------------------
# validation walk


class _Problems:
    def __init__(self, source: str, origins: Mapping[str, str], memo: dict[Any, Any] | None = None):
        self.source = source
        self.origins = origins
        self.items: list[str] = []
        self.memo: dict[Any, Any] = memo if memo is not None else {}

    def origin(self, path: str) -> str:
        best = ""
        for p in self.origins:
            if (path == p or path.startswith(p + ".") or path.startswith(p + "[")) and len(p) > len(best):
                best = p
        return self.origins[best] if best else self.source

    def add(self, path: str, message: str, value: Any = Problem.NO_VALUE) -> None:
        source = self.origin(path)
        self.items.append(Problem(f"{source}: {message}", source=source, key=path, value=value))


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _check_field(f: Field, value: Any, path: str, problems: _Problems) -> Any:
    try:
        return f.check(value)
    except FieldError as e:
        msg = f"{path} = {format_value(value)}: {e}"
        choices = f.allowed(value) if isinstance(value, str) else None
        if choices and f.type == "str[]" and value in choices:  # one set, not a list of them
            msg += f'; did you mean ["{value}"]?'
        elif choices:
            msg += schema.suggestion_text(value, choices).replace("'", '"')
        problems.add(path, msg, value)
        return None


#: the types of a settings tree's leaves, which :func:`tree_copy` shares instead of visiting
_LEAVES = frozenset({str, int, float, bool, type(None)})


def tree_copy(value: Any) -> Any:
    """A copy of resolved settings (dicts and lists of plain values), faster than ``copy.deepcopy``."""
    if isinstance(value, dict):
        return {k: v if type(v) in _LEAVES else tree_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [v if type(v) in _LEAVES else tree_copy(v) for v in value]
    return value


def _walk(table: Table, raw: Any, path: str, problems: _Problems) -> dict[str, Any]:
    """The resolved table at ``path``: its values checked, its defaults filled in.

    A table of the first two levels whose raw value an earlier run of a sweep resolved without a
    problem is resolved from the validation pass's memo (a copy): the walk is a function of the
    table, the raw value and the registries, which the memo also holds. Its key is the raw value's
    ``repr``, which tells ``1``, ``1.0`` and ``true`` apart.
    """
    if path and path.count(".") <= 1 and isinstance(raw, Mapping):
        # a table a sweep's runs share (run_raw.path_copy) is the same object run after run: its
        # text is made once (the last one seen at each path is kept, with the table itself)
        seen = problems.memo.get(("repr", path))
        if seen is not None and seen[0] is raw:
            text = seen[1]
        else:
            text = repr(raw)
            problems.memo[("repr", path)] = (raw, text)
        key = ("walk", path, text)
        hit = problems.memo.get(key)
        if hit is not None:
            return tree_copy(hit)
        before = len(problems.items)
        resolved = _walk_table(table, raw, path, problems)
        if len(problems.items) == before:
            problems.memo[key] = tree_copy(resolved)
        return resolved
    return _walk_table(table, raw, path, problems)


def _walk_table(table: Table, raw: Any, path: str, problems: _Problems) -> dict[str, Any]:
    if not isinstance(raw, Mapping):
        problems.add(path, f"{path} = {format_value(raw)}: expected a table, got {describe_type(raw)}")
        return {}
    if table.mapping:
        out: dict[str, Any] = {}
        for k, v in raw.items():
            p = _join(path, k)
            try:
                out[k] = table.mapping_check(k, v) if table.mapping_check else v
            except KeyError as e:
                what = "key" if e.args[0].startswith(" cannot") else "unknown key"
                problems.add(p, f"{what} '{p}' (= {format_value(v)}){e.args[0]}", v)
            except FieldError as e:
                problems.add(p, f"{p} = {format_value(v)}: {e}", v)
        return dict(sorted(out.items()))

    resolved: dict[str, Any] = {}
    variant: str | None = None
    context = ""
    given = variant_of(table, raw)  # the kind asked for (or the default): see get_variants
    variants = table.get_variants(problems.memo, given if isinstance(given, str) else None)
    if table.discriminator is not None:
        dpath = _join(path, table.discriminator)
        dfield = table.field(table.discriminator)
        assert dfield is not None
        if table.discriminator in raw:
            value = raw[table.discriminator]
            if not isinstance(value, str):
                problems.add(
                    dpath,
                    f"{dpath} = {format_value(value)}: expected a string, got {describe_type(value)}",
                    value,
                )
            elif value not in variants:
                choices = ", ".join(f'"{c}"' for c in variants)
                problems.add(
                    dpath,
                    f"{dpath} = {format_value(value)}: must be one of {choices}"
                    + schema.suggestion_text(value, variants).replace("'", '"'),
                    value,
                )
            else:
                variant = value
        elif dfield.required:
            problems.add(dpath, f"missing required key '{dpath}' ({dfield.doc})")
        else:
            variant = dfield.default
        if variant is not None:
            resolved[table.discriminator] = variant
            context = f' for {table.discriminator} "{variant}"'
    fields = {f.name: f for f in table.fields_for(variant, problems.memo)}
    children = {c.name: c for c in table.children_for(variant)}
    for key, value in raw.items():
        p = _join(path, key)
        if key == table.discriminator:
            continue
        if key in fields:
            resolved[key] = _check_field(fields[key], value, p, problems)
        elif key in children:
            if not children[key].custom:
                resolved[key] = _walk(children[key], value, p, problems)
        elif variant is None and table.discriminator is not None and table.discriminator in raw:
            continue  # the variant itself is wrong; its keys cannot be judged
        else:
            owners = [v.name for v in variants.values() if any(f.name == key for f in v.fields)]
            if key in {c.name for c in table.children} and table.children_variant:
                owners = [table.children_variant]
            if owners and variant is not None:
                hint = f'; it belongs to {table.discriminator} "{owners[0]}"'
            else:
                names = list(fields) + list(children)
                hint = schema.suggestion_text(p, [_join(path, n) for n in names])
            problems.add(p, f"unknown key '{p}' (= {format_value(value)}){context}{hint}", value)
    for name, f in fields.items():
        if name in resolved or name == table.discriminator:
            continue
        if f.required:
            p = _join(path, name)
            unit = f" [{f.unit}]" if f.unit else ""
            problems.add(p, f"missing required key '{p}'{context} ({f.doc}{unit})")
        else:
            resolved[name] = copy.deepcopy(f.default)
    for name, child in children.items():
        if name not in resolved and not child.custom:
            resolved[name] = _walk(child, {}, _join(path, name), problems)
    return resolved


def _controller_slots(settings: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    ctrl = settings.get("controller", {})
    if ctrl.get("name") == "composite":
        return [(f"controller.{k}", ctrl.get(k, {})) for k in ("depth", "heading", "speed")]
    return [("controller", ctrl)]


def _check_controllers(settings: dict[str, Any], problems: _Problems) -> None:
    """Builds each controller's settings, then the controller (cheap), so their checks run now.

    A refused setting is reported at its key path.
    """
    if "registry" not in problems.memo:
        problems.memo["registry"] = ctl.registry()
    reg = problems.memo["registry"]
    # a controller table an earlier run of the sweep built without a problem: its sample time
    memo_key = ("controller", _exact_key(settings.get("controller")))
    period = problems.memo.get(memo_key)
    if period is not None:
        _check_period(settings, period, problems)
        return
    ok = True
    for path, table in _controller_slots(settings):
        name = table.get("name")
        if name in (None, "none", "composite"):
            continue
        params = ctl.settings_params(table)
        try:
            ctl.check_params(name, params, reg)
        except ValueError as e:
            ok = False
            key_of = getattr(e, "key", None)  # a SettingsError names its setting as data
            if key_of in params and getattr(e, "must", ""):
                key = _join(path, key_of)
                value = params[key_of]
                problems.add(key, f"{key} = {format_value(value)}: out of range: must be {e.must}", value)
            else:
                problems.add(path, f'{path} (controller "{name}"): {e}')
    if ok:
        try:
            controller = ctl.make(settings["controller"], reg)
        except ValueError as e:
            problems.add("controller", f"controller: {e}")
            return
        problems.memo[memo_key] = controller.sample_time
        _check_period(settings, controller.sample_time, problems)


def _check_period(settings: dict[str, Any], period: float, problems: _Problems) -> None:
    """Refuses a duration that is not a whole number of control periods, or too long a log."""
    duration = settings["duration"]
    if not whole_steps(duration, period):
        problems.add(
            "duration",
            f"duration = {format_value(duration)}: must be a whole number of control "
            f"periods ({format_value(period)} s, the controller's sample time)",
        )
    else:
        _check_memory(settings, period, problems)


def _check_memory(settings: dict[str, Any], period: float, problems: _Problems) -> None:
    """Refuses a run whose estimated peak memory (the process and its whole series) exceeds the limit."""
    need, samples, cols = cost.log_bytes(settings, period)
    limit, how = cost.memory_limit(settings)
    if need > limit:
        problems.add(
            "duration",
            f"duration = {format_value(settings['duration'])}: the run would need about "
            f"{cost.gib(need)} of memory ({samples} samples of {format_value(period)} s x about {cols} "
            f"columns, and the process), more than {cost.gib(limit)} ({how}); shorten duration, lengthen the "
            "controller's sample_time, set logging.hydro = false or raise limits.memory",
        )


def _resolve_vehicle(settings: dict[str, Any], raw: Mapping[str, Any], problems: _Problems) -> None:
    """Reads ``plant.vehicle`` and, for a vehicle other than the default, its defaults."""
    value = settings["plant"]["vehicle"]
    if value == DEFAULT_VEHICLE:
        return
    try:
        canonical, vehicle = vehicle_defaults.resolve_vehicle(value, problems.source)
    except (FileNotFoundError, ValueError) as e:
        problems.add("plant.vehicle", f"plant.vehicle = {format_value(value)}: {e}", value)
        return
    settings["plant"]["vehicle"] = canonical
    why = vehicle_model.compile_problem(canonical)  # what only MuJoCo's compiler sees (a missing mesh)
    if why is not None:
        problems.add("plant.vehicle", f"plant.vehicle = {format_value(value)}: {why}", value)
        return
    vehicle_defaults.apply(settings, raw, vehicle, problems.memo)


def _check_plant(settings: dict[str, Any], problems: _Problems) -> None:
    """The plugin's config rules and physically possible coefficients, for both plants.

    A ``[plant]`` table an earlier run of the pass checked without a problem is not checked again.
    """
    passed = ("plant checked", _exact_key(settings["plant"]))
    if passed in problems.memo:
        return
    before = len(problems.items)
    plant_checks.check_scenario(settings, problems.add, problems.memo)  # against plant.vehicle
    if len(problems.items) == before:
        problems.memo[passed] = True


def _exact_key(value: Any) -> Any:
    """A memo key of a settings table: :func:`~auv_env.core.settings.exact_key`, else its ``repr``."""
    key = exact_key(value)
    return key if key is not None else repr(value)


# ---- the sea (issue 11): environment and disturbance.waves
def _check_sea(settings: dict[str, Any], problems: _Problems, plant: Any) -> None:
    """Waves need a plant that models the sea and the free surface; so does a sea floor."""
    waves = settings.get("disturbance", {}).get("waves", {})
    env = settings.get("environment", {})
    kind = waves.get("kind", "none") if isinstance(waves, Mapping) else "none"
    name = settings["plant"]["kind"]
    if kind != "none" and not plant.sea:
        problems.add(
            "disturbance.waves.kind",
            f'disturbance.waves.kind = "{kind}": the {name} plant has no waves; '
            f'use plant.kind = "{plant_kinds.first_with("sea")}"',
            kind,
        )
    elif kind != "none" and env.get("surface") is False:
        problems.add(
            "disturbance.waves.kind",
            f'disturbance.waves.kind = "{kind}": waves need the free surface; set environment.surface = true',
            kind,
        )
    floor = env.get("floor_depth")
    if not plant.sea and isinstance(floor, float) and math.isfinite(floor):
        problems.add(
            "environment.floor_depth",
            f"environment.floor_depth = {format_value(floor)}: the {name} plant has no sea floor; "
            f'use plant.kind = "{plant_kinds.first_with("sea")}"',
            floor,
        )
    elif isinstance(floor, float) and math.isfinite(floor):
        z0 = settings.get("initial", {}).get("position", [0.0, 0.0, 0.0])[2]
        height = waves.get("height") if kind != "none" else None
        if isinstance(z0, float) and z0 >= floor:
            problems.add(
                "environment.floor_depth",
                f"environment.floor_depth = {format_value(floor)}: the vehicle starts below the floor "
                f"(initial.position[2] = {format_value(z0)} m, depth positive down)",
                floor,
            )
        elif isinstance(height, float) and height >= floor:
            problems.add(
                "environment.floor_depth",
                f"environment.floor_depth = {format_value(floor)}: the waves are higher than the water "
                f"is deep (disturbance.waves.height = {format_value(height)} m; deep-water waves)",
                floor,
            )


# ---- end of the sea


def _check_consistency(settings: dict[str, Any], problems: _Problems) -> None:
    """Checks that involve several keys."""
    dt = settings["plant"]["timestep"]
    for path, table in _controller_slots(settings):
        period = table.get("sample_time")
        if isinstance(period, float) and period > 0:
            if not whole_steps(period, dt):
                problems.add(
                    f"{path}.sample_time",
                    f"{path}.sample_time = {format_value(period)}: must be a "
                    f"whole multiple of plant.timestep = {format_value(dt)} s",
                )

    try:
        plant = plant_kinds.kind_of(settings)
    except LookupError as e:
        name = settings["plant"]["kind"]
        problems.add("plant.kind", f'plant.kind = "{name}": {e}', name)
        return
    if not plant.fin_dynamics:
        act = settings["actuators"]
        for key, default in (("fin_tau", 0.0), ("fin_rate", math.inf)):
            if act[key] != default:
                problems.add(
                    f"actuators.{key}",
                    f"actuators.{key} = {format_value(act[key])}: the {settings['plant']['kind']} plant "
                    f"has no fin dynamics; leave it at {format_value(default)} or use plant.kind = "
                    f'"{plant_kinds.first_with("fin_dynamics")}"',
                    act[key],
                )
    _check_sea(settings, problems, plant)
    _check_kinds(settings, problems)


def _kind_tables(settings: Mapping[str, Any]) -> list[tuple[str, str, str | None, Mapping[str, Any]]]:
    """(family, key path, slot, resolved table) of every registry-backed table of a scenario."""
    out: list[tuple[str, str, str | None, Mapping[str, Any]]] = []
    for channel, table in settings.get("reference", {}).items():
        out.append(("reference", f"reference.{channel}", None, table))
    for slot, table in settings.get("disturbance", {}).items():
        out.append(("disturbance", f"disturbance.{slot}", slot, table))
    for slot, table in settings.get("sensors", {}).items():
        out.append(("sensor", f"sensors.{slot}", slot, table))
    return out


def _check_kinds(settings: dict[str, Any], problems: _Problems) -> None:
    """Each kind's own checks among its settings (e.g. a ramp ends after it starts)."""
    for family, path, slot, table in _kind_tables(settings):
        if not isinstance(table, Mapping) or table.get("kind") in (None, "none", "ideal"):
            continue
        reg = schema.family_registry(family, problems.memo, builtins_only=True)
        name = f"{slot}.{table['kind']}" if reg.slotted else table["kind"]
        if name not in reg:  # a third-party kind: read the entry points
            reg = schema.family_registry(family, problems.memo)
        try:
            cls = reg.get(name)
        except LookupError as e:
            problems.add(f"{path}.kind", f'{path}.kind = "{table["kind"]}": {e}', table["kind"])
            continue
        check = getattr(cls, "scenario_problems", None)
        for key, message in check(table, path) if check is not None else ():
            problems.add(key, message)


def walk_settings(
    raw: Mapping[str, Any],
    source: str,
    origins: Mapping[str, str] | None = None,
    memo: dict[Any, Any] | None = None,
) -> dict[str, Any]:
    """The first step of :func:`resolve`: ``raw``'s tables walked against the schema.

    Every value checked by its field, every default filled in, the variants chosen; not yet the
    checks of the whole settings (vehicle, timestep default, consistency, plant, controllers).

    Raises:
        ScenarioError: every problem the walk found, one per line.
    """
    problems = _Problems(source, origins or {}, memo)
    settings = _walk(schema.ROOT, {k: v for k, v in raw.items() if k != "sweep"}, "", problems)
    if problems.items:
        raise ScenarioError(problems.items)
    return settings


def resolve(
    raw: Mapping[str, Any],
    source: str,
    origins: Mapping[str, str] | None = None,
    default_name: str = "",
    memo: dict[Any, Any] | None = None,
    walked: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Validates a scenario (without its sweep table) and fills in every default.

    Args:
        raw: the scenario as parsed from TOML, overrides applied.
        source: where it came from, for messages (the file path).
        origins: key path -> label for values not from the file (``--set``, the sweep).
        default_name: the name when the scenario has none (the file's stem).
        memo: cache of registry-backed variants, to share between the runs of a sweep.
        walked: what :func:`walk_settings` gives for ``raw`` (a sweep's run made from its first
            run's, :mod:`auv_env.scenario.sweep_template`), taken in place of walking ``raw``
            (and changed in place).

    Returns:
        The resolved settings: every schema key with its value.

    Raises:
        ScenarioError: every problem found, one per line.
    """
    problems = _Problems(source, origins or {}, memo)
    raw = {k: v for k, v in raw.items() if k != "sweep"}
    settings = _walk(schema.ROOT, raw, "", problems) if walked is None else walked
    if not problems.items:
        _resolve_vehicle(settings, raw, problems)
    if not problems.items:  # plant.timestep not stated: the plant kind's default (issue 15)
        sample_times = [t.get("sample_time") for _, t in _controller_slots(settings)]
        timestep_default.apply(settings, raw, sample_times)
    if not problems.items:
        _check_consistency(settings, problems)
        _check_plant(settings, problems)
    if not problems.items:
        _check_controllers(settings, problems)
    if not settings.get("name"):
        settings["name"] = default_name or "scenario"
        if re.fullmatch(_name_pattern(), settings["name"]) is None:  # the file name: the key's rule
            problems.items.append(
                f"{source}: no `name` key, and the file name {settings['name']!r} is not a scenario "
                "name (letters, digits, `_`, `.`, `-`, not starting with `.`); add a `name` key"
            )
    if problems.items:
        raise ScenarioError(problems.items)
    return settings


def _name_pattern() -> str:
    """The rule of the ``name`` key (its schema pattern), which a file name used as the name obeys too."""
    return next(f.pattern for f in schema.ROOT.fields if f.name == "name")


# ------------------------------------------------------------------------------------------
# overrides and files


def parse_value(text: str) -> Any:
    """Parses a ``--set`` value.

    TOML syntax (``2``, ``1.5``, ``inf``, ``true``, ``[0, 0, 4]``, ``"x"``), falling back to the text
    itself as a string (``--set plant.kind=mujoco6dof``).
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # not TOML, or nested too deep: the text
        return text


def parse_override(text: str) -> tuple[KeyPath, Any]:
    """Splits ``KEY=VALUE`` into a key path and a typed value.

    Raises:
        ScenarioError: no ``=``, or the key is not a key path.
    """
    if "=" not in text:
        raise ScenarioError(f"{SET_LABEL} {text}: expected KEY=VALUE, e.g. controller.depth.k1=1.2")
    key, _, value = text.partition("=")
    try:
        kp = KeyPath.parse(key.strip())
    except ValueError as e:
        raise ScenarioError(f"{SET_LABEL} {text}: {e}") from None
    return kp, parse_value(value.strip())


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str], origins: dict[str, str]) -> list[str]:
    """Applies ``KEY=VALUE`` overrides to ``raw`` (in place), recording their origin.

    Returns:
        Notes for the user: one per override that dropped keys of the file (a changed ``kind`` or
        controller ``name``), naming them.

    Raises:
        ScenarioError: a malformed override or an unknown key (with a did-you-mean).
    """
    problems: list[str] = []
    notes: list[str] = []
    for text in overrides:
        try:
            kp, value = parse_override(text)
        except ScenarioError as e:
            problems.extend(e.problems)
            continue
        try:
            if str(kp) == "sweep.runs":
                raise KeyError(f"'{kp}' cannot be set; auv sweep --runs N runs the first N draws")
            if kp.keys[0] == "sweep":
                raise KeyError(f"'{kp}' cannot be set; sweep tables are edited in the file")
            dropped = set_path(raw, kp, value)
            if dropped:
                notes.append(f"{SET_LABEL} {text} dropped {', '.join(dropped)} (not keys of {value!r})")
        except KeyError as e:
            problems.append(f"{SET_LABEL} {text}: {e.args[0]}")
            continue
        except ValueError as e:
            problems.append(f"{SET_LABEL} {text}: {e}")
            continue
        origins[str(kp)] = f"{SET_LABEL} {text}"
    if problems:
        raise ScenarioError(problems)
    return notes
