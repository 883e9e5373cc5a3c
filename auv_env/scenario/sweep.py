"""Sweeps: a grid over any keys and Monte Carlo draws, each run with a stable id and its own seed.

A ``[sweep]`` table turns one scenario into many runs:

* ``[sweep.grid]``: key path -> list of values; the runs are the Cartesian product (in file order).
* ``[sweep.random]``: key path -> distribution; ``runs`` draws per grid point. Draw ``i`` of a key
  comes from a generator seeded by (``sweep.seed``, ``i``, the key), so the draws do not depend on
  the order of the keys, on the other keys, or on the grid point (every grid point sees the same
  draws: common random numbers).
* Each run's ``seed`` (noise, Gauss-Markov current) is derived from the scenario's ``seed``, the
  draw index and the run's swept values (``seeds = "per_run"``), or is the scenario's own seed
  (``seeds = "common"``).

Every run is resolved and validated like a file before anything runs. Its id is the scenario name
and a hash of its resolved settings (seed included, ``description`` excluded), so the same
settings always give the same id, whatever the sweep they come from.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from auv_env.core import jsonvalues
from auv_env.core.fields import Field, FieldError, describe_type, format_value
from auv_env.core.jsonvalues import replace_nonfinite
from auv_env.core.pieced_text import PiecedText
from auv_env.core.vehicle import DEFAULT_VEHICLE
from auv_env.scenario import schema, vehicle_defaults
from auv_env.scenario.draws import uniform_draws
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.resolve import KeyPath, Scenario, lookup_field, resolve
from auv_env.scenario.run_raw import RunRaw
from auv_env.scenario.sweep_template import SweepTemplate

#: keys a ``[sweep.random]`` distribution table may hold, by ``dist``
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "choice": ("values",),
}


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of a scenario or sweep, ready to execute.

    Attributes:
        run_id: ``<scenario name>-<12 hex digits of the settings hash>``.
        index: position in the sweep (0 for a single run).
        settings: resolved settings of this run (its seed included). The runs of a sweep share
            the tables they have alike (:mod:`auv_env.scenario.sweep_template`): read them, and
            change a copy (:func:`~auv_env.scenario.resolve.tree_copy`), never the run's own.
        swept: key path -> value of the swept keys of this run (empty for a single run).
        source: the scenario file.
        overrides: key path -> what on the command line set it (``--set KEY=VALUE``, ``--runs N``);
            recorded in the run's summary, not part of its id.
    """

    run_id: str
    index: int
    settings: dict[str, Any]
    swept: dict[str, Any]
    source: str
    overrides: dict[str, str] = dataclasses.field(default_factory=dict)

    @property
    def seed(self) -> int:
        """The run's own seed."""
        return int(self.settings["seed"])


def jsonable(value: Any) -> Any:
    """A JSON-safe copy: non-finite floats become the strings "inf", "-inf", "nan"."""
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, np.floating | np.integer):
        return jsonable(value.item())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [jsonable(v) for v in value]
    return value


#: jsonable's strings for the non-finite numbers' tokens (:func:`canonical_json`)
_NONFINITE_TEXT = {"Infinity": '"inf"', "-Infinity": '"-inf"', "NaN": '"nan"'}


def canonical_json(value: Any) -> str:
    """Sorted-key, compact JSON of ``jsonable(value)`` (the hashing form).

    Settings of plain values with string keys (every resolved scenario's, whose keys come from TOML
    and the schema) are encoded as they are, by the C encoder, without the copy :func:`jsonable`
    makes; the non-finite numbers' tokens (``Infinity``, ``NaN``) outside strings then become the
    strings ``jsonable`` gives them: the same text (``tests/test_scenario_sweep.py`` checks it on
    every shipped scenario). A numpy value makes ``json`` refuse, and the copy is made.
    """
    try:
        text = jsonvalues.dumps(value, sort_keys=True, compact=True)
    except (TypeError, ValueError):  # numpy scalars, mixed key types: the JSON-safe copy
        return json.dumps(jsonable(value), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return replace_nonfinite(text, _NONFINITE_TEXT)


#: top-level keys that do not determine a run's results (not hashed into its id)
NOT_HASHED = ("description", "limits")
#: ``[logging]`` keys left out of the hash at these values (what the file holds: every column, every
#: sample, float64), so runs keep the ids they had before the keys
LOGGING_DEFAULTS: dict[str, Any] = {"every": 1, "columns": ["all"], "dtype": "float64"}
_UNSET = object()


def settings_hash(settings: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the settings that determine a run's results (not ``description``, ``limits``).

    A ``[sensors]`` table with every slot ideal is left out, and so is ``plant.vehicle`` when it is
    the default vehicle, so runs keep the ids they had before the sensor layer and the vehicle key;
    a vehicle folder is hashed by its content (``vehicle_defaults.hashed_form``), not its path.
    """
    return _hex(canonical_json(_hashed_material(settings)))


def _hex(text: str) -> str:
    """The SHA-256 (hex) of a hashed text."""
    return hashlib.sha256(text.encode()).hexdigest()


def _hashed_material(settings: Mapping[str, Any]) -> dict[str, Any]:
    """What :func:`settings_hash` encodes of ``settings`` (see there)."""
    material = {k: v for k, v in settings.items() if k not in NOT_HASHED}
    if all(t.get("kind") == "ideal" for t in material.get("sensors", {}).values()):
        material.pop("sensors", None)  # ideal sensors (the default): the ids runs had before sensors
    logging = material.get("logging")
    if isinstance(logging, Mapping):  # the file-shaping keys at their defaults: the ids runs had before them
        material["logging"] = {k: v for k, v in logging.items() if LOGGING_DEFAULTS.get(k, _UNSET) != v}
    plant = material.get("plant")
    if isinstance(plant, Mapping) and plant.get("vehicle") == DEFAULT_VEHICLE:
        # the default vehicle: the ids runs had before plant.vehicle
        material["plant"] = {k: v for k, v in plant.items() if k != "vehicle"}
    elif isinstance(plant, Mapping) and isinstance(plant.get("vehicle"), str):
        # a vehicle folder by its content, not where it lies (vehicle_defaults.hashed_form)
        material["plant"] = {**plant, "vehicle": vehicle_defaults.hashed_form(plant["vehicle"])}
    return material


def run_id(settings: Mapping[str, Any]) -> str:
    """The stable id of a run: ``<name>-<first 12 hex digits of settings_hash>``."""
    return _id_of(settings, settings_hash(settings))


def _id_of(settings: Mapping[str, Any], digest: str) -> str:
    return f"{settings['name']}-{digest[:12]}"


#: top-level keys whose hashed form depends on their values (:func:`_hashed_material`), and the
#: plant's vehicle: a sweep over a key in them hashes each run's settings whole
_SHAPED = frozenset((*NOT_HASHED, "sensors", "logging"))


class _SweepIds:
    """The :func:`run_id` of each run of a sweep whose runs differ only at its swept fields.

    Each run's hashed text is made by a :class:`~auv_env.core.pieced_text.PiecedText` around the
    swept fields' values and the seed (a run whose settings differ elsewhere too is hashed whole);
    where a swept field lies in a table whose hashed form depends on its values, each run's
    settings are hashed whole. The ids are :func:`run_id`'s (``tests/test_sweep_template.py``).

    Args:
        sites: the keys of each swept field (the whole field for a ``key[i]``) and of the seed.
    """

    def __init__(self, sites: list[tuple[str, ...]]):
        usable = all(k and k[0] not in _SHAPED and k[:2] != ("plant", "vehicle") for k in sites)
        #: the runs' hashed texts (None: each run's settings hashed whole)
        self.hashed = PiecedText(sites, canonical_json, _hashed_material) if usable else None

    def __call__(self, settings: dict[str, Any]) -> str:
        if self.hashed is None:
            return run_id(settings)
        return _id_of(settings, _hex(self.hashed.text(settings)))


def _key_int(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def derived_seed(base: int, draw: int, swept: Mapping[str, Any]) -> int:
    """A run's own seed (0 <= seed < 2**31) from the base seed, draw index and swept values."""
    material = canonical_json({"seed": base, "draw": draw, "swept": swept})
    return _key_int(material) % (2**31)


# ------------------------------------------------------------------------------------------
# validation


def _sweep_field(key: str) -> Field:
    return next(f for f in schema.SWEEP.fields if f.name == key)


def _key_field(key: str, where: str, source: str, problems: list[str]) -> Field | None:
    try:
        kp = KeyPath.parse(key)
    except ValueError as e:
        problems.append(f"{source}: {where}: {e}")
        return None
    if kp.keys[0] in ("sweep", "name"):
        problems.append(f"{source}: {where}: '{kp}' cannot be swept")
        return None
    try:
        return lookup_field(key, None)
    except KeyError as e:
        problems.append(f"{source}: {where}: {e.args[0]}")
        return None


def _check(f: Field, value: Any, where: str, source: str, problems: list[str]) -> Any:
    try:
        return f.check(value)
    except FieldError as e:
        problems.append(f"{source}: {where} = {format_value(value)}: {e}")
        return None


def validate_sweep(sweep: Any, raw: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Checks a ``[sweep]`` table and returns it with defaults filled in.

    Checks the keys of the table, that every swept key path exists (with a did-you-mean), that
    grid values and distribution bounds fit the key's type and range; :func:`expand` then
    validates every run in full.

    Raises:
        ScenarioError: every problem found, naming the file, the key and the value.
    """
    problems: list[str] = []
    if not isinstance(sweep, Mapping):
        raise ScenarioError(
            f"{source}: sweep = {format_value(sweep)}: expected a table, got {describe_type(sweep)}"
        )
    out: dict[str, Any] = {}
    names = [f.name for f in schema.SWEEP.fields] + ["grid", "random"]
    for key, value in sweep.items():
        p = f"sweep.{key}"
        if key in ("grid", "random"):
            continue
        f = next((f for f in schema.SWEEP.fields if f.name == key), None)
        if f is None:
            hint = schema.suggestion_text(p, [f"sweep.{n}" for n in names])
            problems.append(f"{source}: unknown key '{p}' (= {format_value(value)}){hint}")
            continue
        out[key] = _check(f, value, p, source, problems)
    for f in schema.SWEEP.fields:
        out.setdefault(f.name, f.default)

    grid = sweep.get("grid", {})
    out["grid"] = {}
    if not isinstance(grid, Mapping):
        problems.append(
            f"{source}: sweep.grid = {format_value(grid)}: expected a table, got {describe_type(grid)}"
        )
        grid = {}
    for key, values in grid.items():
        where = f'sweep.grid."{key}"'
        f = _key_field(key, where, source, problems)
        if f is None:
            continue
        if not isinstance(values, list) or not values:
            problems.append(
                f"{source}: {where} = {format_value(values)}: expected a non-empty list of values"
            )
            continue
        checked = [_check(f, v, f"{where}[{i}]", source, problems) for i, v in enumerate(values)]
        out["grid"][key] = checked

    rnd = sweep.get("random", {})
    out["random"] = {}
    if not isinstance(rnd, Mapping):
        problems.append(
            f"{source}: sweep.random = {format_value(rnd)}: expected a table, got {describe_type(rnd)}"
        )
        rnd = {}
    for key, spec in rnd.items():
        where = f'sweep.random."{key}"'
        f = _key_field(key, where, source, problems)
        if f is None:
            continue
        if key in out["grid"]:
            problems.append(f"{source}: {where}: the key is also in sweep.grid")
            continue
        if not isinstance(spec, Mapping):
            problems.append(
                f"{source}: {where} = {format_value(spec)}: expected a table such as "
                '{dist = "uniform", low = 0.0, high = 1.0}'
            )
            continue
        dist = spec.get("dist")
        if dist not in DISTRIBUTIONS:
            choices = ", ".join(f'"{d}"' for d in DISTRIBUTIONS)
            problems.append(f"{source}: {where}.dist = {format_value(dist)}: must be one of {choices}")
            continue
        wanted = DISTRIBUTIONS[dist]
        extra = [k for k in spec if k not in wanted and k != "dist"]
        missing = [k for k in wanted if k not in spec]
        for k in extra:
            problems.append(
                f"{source}: unknown key '{where}.{k}' for dist \"{dist}\"; expected " + ", ".join(wanted)
            )
        for k in missing:
            problems.append(f"{source}: missing required key '{where}.{k}' for dist \"{dist}\"")
        if extra or missing:
            continue
        if f.type not in ("float", "int") and dist != "choice":
            problems.append(
                f"{source}: {where}: dist \"{dist}\" needs a numeric key; '{key}' is {f.type_text()}"
            )
            continue
        if dist == "uniform":
            lo = _check(f, spec["low"], f"{where}.low", source, problems)
            hi = _check(f, spec["high"], f"{where}.high", source, problems)
            if lo is not None and hi is not None and not lo < hi:
                problems.append(
                    f"{source}: {where}.high = {format_value(spec['high'])}: must be > "
                    f"low = {format_value(spec['low'])}"
                )
            elif lo is not None and hi is not None and (math.isinf(lo) or math.isinf(hi)):
                problems.append(f"{source}: {where}: low and high must be finite")
            out["random"][key] = {"dist": dist, "low": lo, "high": hi}
        elif dist == "normal":
            num = Field("mean", "float")
            mean = _check(num, spec["mean"], f"{where}.mean", source, problems)
            std = _check(
                Field("std", "float", low=0.0, high=math.inf, low_open=True, high_open=True),
                spec["std"],
                f"{where}.std",
                source,
                problems,
            )
            out["random"][key] = {"dist": dist, "mean": mean, "std": std}
        else:
            values = spec["values"]
            if not isinstance(values, list) or not values:
                problems.append(
                    f"{source}: {where}.values = {format_value(values)}: expected a non-empty list"
                )
                continue
            checked = [_check(f, v, f"{where}.values[{i}]", source, problems) for i, v in enumerate(values)]
            out["random"][key] = {"dist": dist, "values": checked}
    if problems:
        raise ScenarioError(problems)
    return out


# ------------------------------------------------------------------------------------------
# expansion


def _draw(spec: Mapping[str, Any], field: Field, rng: np.random.Generator) -> Any:
    d = spec["dist"]
    if d == "uniform":
        v = float(rng.uniform(spec["low"], spec["high"]))
    elif d == "normal":
        v = float(rng.normal(spec["mean"], spec["std"]))
    else:
        return copy.deepcopy(spec["values"][int(rng.integers(len(spec["values"])))])
    return _typed(v, field)


def _typed(v: float, field: Field) -> Any:
    """A drawn number as the key's type (an int key: rounded)."""
    return int(round(v)) if field.type == "int" else v


def _uniform_draws(seed: int, runs: int, rnd: Mapping[str, Mapping[str, Any]]) -> dict[str, list[float]]:
    """Every draw index's value of each uniform key, at once (:mod:`auv_env.scenario.draws`).

    A key whose range NumPy refuses is left out: its runs take NumPy's own path, and its error.
    """
    out = {}
    for key, spec in rnd.items():
        if spec["dist"] == "uniform":
            with contextlib.suppress(ValueError):
                out[key] = uniform_draws(seed, runs, _key_int(key), float(spec["low"]), float(spec["high"]))
    return out


#: the key every run of a sweep sets besides the swept ones
SEED = KeyPath(("seed",))


def _is_discriminator(key: str) -> bool:
    return key.endswith(".kind") or key.endswith(".name") or key == "controller.name"


def _overlaps(a: str, b: str) -> bool:
    """One key path is the other or lies inside it (``x.y`` and ``x.y.z``, ``x.y`` and ``x.y[1]``)."""
    short, long = sorted((a, b), key=len)
    return long == short or long.startswith(short + ".") or long.startswith(short + "[")


def single_run(scenario: Scenario) -> RunSpec:
    """The scenario's one run (its sweep table, if any, ignored)."""
    settings = copy.deepcopy(scenario.settings)
    return RunSpec(run_id(settings), 0, settings, {}, scenario.source, dict(scenario.origins))


#: the origin label of ``auv sweep --runs N``
RUNS_LABEL = "--runs"


def first_draws(scenario: Scenario, runs: int) -> Scenario:
    """The scenario with ``runs`` Monte Carlo draws per grid point (``auv sweep --runs N``).

    Draw ``i`` depends only on (``sweep.seed``, ``i``, the key), so the first ``runs`` draws have the
    same values, seeds and run ids as in the full sweep; ``runs`` above the file's count adds draws.

    Raises:
        ScenarioError: the scenario has no ``[sweep.random]`` draws (one line), or ``runs`` < 1.
    """
    random = (scenario.sweep or {}).get("random") or {}
    if not random:
        what = "its [sweep] has no [sweep.random] table" if scenario.sweep else "it has no [sweep] table"
        raise ScenarioError(
            f"{scenario.source}: {RUNS_LABEL} {runs}: {what}, so there are no random draws to count "
            "(--runs sets how many Monte Carlo draws run)"
        )
    if runs < 1:
        raise ScenarioError(f"{scenario.source}: {RUNS_LABEL} {runs}: must be >= 1")
    sweep = {**scenario.sweep, "runs": int(runs)}
    label = f"{RUNS_LABEL} {runs} (the file has {scenario.sweep['runs']})"
    origins = {**scenario.origins, "sweep.runs": label}
    return dataclasses.replace(scenario, sweep=sweep, origins=origins)


def command_line_overrides(scenario: Scenario) -> dict[str, str]:
    """Key path -> what on the command line set it (``--set KEY=VALUE``, ``--runs N``), in order."""
    return dict(scenario.origins)


#: the most runs :func:`expand` expands unless told otherwise (``auv sweep --max-runs``)
DEFAULT_MAX_RUNS = 100_000


def sweep_size(scenario: Scenario) -> int:
    """How many runs the sweep expands to, before removing duplicates (computed, not expanded)."""
    if scenario.sweep is None:
        return 1
    n = scenario.sweep["runs"]
    for values in scenario.sweep["grid"].values():
        n *= len(values)
    return n


def check_sweep_size(scenario: Scenario, max_runs: int = DEFAULT_MAX_RUNS) -> int:
    """The sweep's size, if at most ``max_runs``.

    Raises:
        ScenarioError: a larger sweep (the message gives the factors and the limit).
    """
    n = sweep_size(scenario)
    if n > max_runs:
        sw = scenario.sweep or {}
        factors = [f'{len(v)} values of "{k}"' for k, v in sw.get("grid", {}).items()]
        if sw.get("runs", 1) > 1:
            factors.append(f"sweep.runs = {sw['runs']}")
        raise ScenarioError(
            f"{scenario.source}: [sweep] has {n} runs ({' x '.join(factors)}), more than the limit of "
            f"{max_runs} (auv sweep --max-runs)"
        )
    return n


def expand(
    scenario: Scenario,
    max_runs: int = DEFAULT_MAX_RUNS,
    progress: Callable[[int, int], None] | None = None,
) -> list[RunSpec]:
    """Every run of the scenario's sweep (one run when it has none), validated.

    Args:
        scenario: the scenario.
        max_runs: refuse a sweep of more runs (its size is computed before anything is expanded).
        progress: called with (runs expanded, total) while expanding.

    Raises:
        ScenarioError: a run's settings are invalid (the message names the swept value), a
            ``--set`` override names a swept key (the sweep would replace its value in every run),
            or the sweep has more than ``max_runs`` runs.
    """
    if scenario.sweep is None:
        return [single_run(scenario)]
    specs, template = _expanded(scenario, max_runs, progress, share=True)
    if template is not None and not template.intact():  # a resolve changed a shared table: none shared
        specs, _ = _expanded(scenario, max_runs, progress, share=False)
    return specs


def _expanded(
    scenario: Scenario,
    max_runs: int,
    progress: Callable[[int, int], None] | None,
    share: bool,
) -> tuple[list[RunSpec], SweepTemplate | None]:
    """:func:`expand` of a sweep, and the template its runs were resolved from (None: each walked)."""
    total = check_sweep_size(scenario, max_runs)
    sw = scenario.sweep
    grid: dict[str, list[Any]] = sw["grid"]
    rnd: dict[str, dict[str, Any]] = sw["random"]
    clashes = []
    for path, origin in scenario.origins.items():
        if path.startswith("sweep."):
            continue  # --runs: the sweep's own table
        for key in list(grid) + list(rnd):
            if _overlaps(path, key):
                table = "sweep.grid" if key in grid else "sweep.random"
                clashes.append(
                    f"{origin}: '{key}' is swept by {table}; the sweep would replace the value in "
                    "every run (edit the sweep table instead)"
                )
    if clashes:
        raise ScenarioError(clashes)
    runs: int = sw["runs"]
    base_seed = int(scenario.settings["seed"])
    memo: dict[Any, Any] = {}  # one registry snapshot for the whole sweep
    fields = {k: lookup_field(k, None, memo) for k in list(grid) + list(rnd)}
    grid_keys = list(grid)
    points = itertools.product(*(grid[k] for k in grid_keys)) if grid_keys else [()]
    specs: list[RunSpec] = []
    seen: dict[str, int] = {}
    problems: list[str] = []
    label = f"{scenario.source} [sweep]"
    every = max(1, total // 200)
    count = 0
    uniform = _uniform_draws(sw["seed"], runs, rnd)
    rnd_keys = sorted(rnd)
    # every run sets the same keys: parsed, and put discriminators first, once
    ordered = sorted([*grid_keys, *rnd_keys], key=lambda k: not _is_discriminator(k))
    paths = {key: KeyPath.parse(key) for key in ordered}
    ordered_paths = [paths[key] for key in ordered]
    run_raw = RunRaw(ordered_paths)
    template: SweepTemplate | None = None  # the swept keys and the seed vary from run to run
    ids: Callable[[dict[str, Any]], str] = run_id
    for point in points:
        for draw in range(runs):
            count += 1
            if progress is not None and (count % every == 0 or count == total):
                progress(count, total)
            swept: dict[str, Any] = dict(zip(grid_keys, point))
            for key in rnd_keys:
                if key in uniform:
                    swept[key] = _typed(uniform[key][draw], fields[key])
                    continue
                rng = np.random.default_rng(np.random.SeedSequence([sw["seed"], draw, _key_int(key)]))
                swept[key] = _draw(rnd[key], fields[key], rng)
            raw = run_raw.copy(scenario.raw)
            origins = dict(scenario.origins)
            try:
                for i, key in enumerate(ordered):
                    run_raw.set(raw, i, swept[key])
                    origins[key] = label
            except ValueError as e:  # an index past the end of the list it names
                raise ScenarioError(f"{label}: '{key}' = {swept[key]!r}: {e}") from None
            except KeyError as e:  # a key the run's variant lacks (its kind is another one)
                raise ScenarioError(
                    f"{label}: '{key}' = {swept[key]!r} is not a key of this run's settings: {e.args[0]}"
                ) from None
            raw["seed"] = base_seed if sw["seeds"] == "common" else derived_seed(base_seed, draw, swept)
            origins["seed"] = label
            try:
                if count == 1:  # the first run: walked once for the others (sweep_template)
                    template = SweepTemplate.of(
                        raw, [*ordered_paths, SEED], scenario.source, origins, memo, share
                    )
                    if template is not None:  # and its ids hashed from the first run's text
                        ids = _SweepIds([keys for keys, _ in template.sites])
                if template is None:
                    settings = resolve(raw, scenario.source, origins, scenario.name, memo)
                else:
                    settings = template.resolve(raw, scenario.source, origins, scenario.name, memo)
                    if count == 2:  # checked once against a full walk
                        walked = resolve(raw, scenario.source, origins, scenario.name, memo)
                        if settings != walked:  # a run the template does not make as a walk does: none
                            template, settings, ids = None, walked, run_id
            except ScenarioError as e:
                problems.extend(e.problems)
                continue
            rid = ids(settings)
            if rid in seen:
                # the same settings twice (e.g. a grid value listed twice): one run
                continue
            seen[rid] = len(specs)
            specs.append(RunSpec(rid, len(specs), settings, swept, scenario.source, dict(scenario.origins)))
    if problems:
        raise ScenarioError(list(dict.fromkeys(problems)))
    return specs, template
