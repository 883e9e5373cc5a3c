"""Every key a scenario file may hold: type, unit, default, range and meaning.

This table is the single description of the scenario format. :mod:`auv_env.scenario.load`
validates files against it and :mod:`auv_env.scenario.docs` generates ``scenarios/README.md``
from it. Controller parameters come from the controllers' own settings dataclasses through the
registry (see :func:`controller_variants`), so a controller's gains are described in one place.
The kinds of plant, reference, disturbance, sensor and measurement noise come the same way from
their registries (:class:`RegistryVariants`): each kind's typed settings class
(:mod:`auv_env.core.settings`) gives its keys.

Frames and units are the paper's: NED world (z is depth, positive down), SNAME body axes, pitch
positive nose up, SI units, angles in radians.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import importlib.metadata
import math
import typing
from typing import Any

from auv_env.core.columns import LOG_SETS
from auv_env.core.fields import REQUIRED, Field, FieldError, Table, Variant
from auv_env.core.paper_constants import U_C
from auv_env.core.registry import doc_line
from auv_env.core.settings import schema_fields
from auv_env.core.vehicle import DEFAULT_VEHICLE, load_vehicle, load_vehicle_params
from auv_env.plants.kinds import BUILTINS
from auv_env.scenario import controllers as ctl
from auv_env.scenario.controllers import unit_of
from auv_env.sim.disturbances import PAPER_HARMONICS as TERMS

#: the default vehicle: its trim speed and fin limit are the defaults below (read from its model file)
_VEHICLE = load_vehicle()

INF = math.inf

# ------------------------------------------------------------------------------------------
# kinds from the registries


def _family_module(family: str) -> Any:
    import importlib

    return importlib.import_module(
        {
            "plant": "auv_env.plants.kinds",
            "reference": "auv_env.sim.references",
            "disturbance": "auv_env.sim.disturbances",
            "sensor": "auv_env.sim.sensors",
        }[family]
    )


def family_registry(family: str, memo: dict[Any, Any] | None = None, builtins_only: bool = False) -> Any:
    """The registry of a family of parts (``plant``, ``reference``, ``disturbance``, ``sensor``).

    Args:
        family: the family.
        memo: a validation pass's cache: the entry points are read once per pass and each
            family's registry is built once.
        builtins_only: only the parts shipped with the testbed (the generated docs).
    """
    key = ("registry", family, builtins_only)
    if memo is not None and key in memo:
        return memo[key]
    eps: Any = False
    if not builtins_only:
        if memo is None:
            eps = True
        else:
            if "entry_points" not in memo:
                memo["entry_points"] = importlib.metadata.entry_points()
            eps = memo["entry_points"]
    reg = _family_module(family).registry(entry_points=eps)
    if memo is not None:
        memo[key] = reg
    return reg


class RegistryVariants:
    """The variants of a table, one per registered kind of a family's slot (computed per pass).

    Args:
        family: the registry family.
        slot: the slot within it (None: a family without slots).
        fixed: variants that are not registered (``none``, ``ideal``), listed first.
        unit: replaces ``{unit}`` in the kinds' units (a reference channel's unit).
        channel_default: the default of fields marked ``channel_default``.
    """

    #: :meth:`auv_env.core.fields.Table.get_variants` passes its memo
    takes_memo = True

    def __init__(
        self,
        family: str,
        slot: str | None = None,
        fixed: tuple[Variant, ...] = (),
        unit: str = "",
        channel_default: Any = dataclasses.MISSING,
    ):
        self.family, self.slot, self.fixed = family, slot, fixed
        self.unit, self.channel_default = unit, channel_default

    def classes(self, memo: dict[Any, Any] | None = None, builtins_only: bool = False) -> dict[str, type]:
        """Kind -> class of the registered kinds."""
        return family_registry(self.family, memo, builtins_only).classes(self.slot)

    def __call__(
        self, memo: dict[Any, Any] | None = None, builtins_only: bool = False, value: Any = None
    ) -> dict[str, Variant]:
        """Name -> variant: the fixed ones, then one per registered kind (fields from its settings).

        Args:
            memo: the validation pass's cache (variants, registries, the entry points read once).
            builtins_only: only the kinds shipped with the testbed.
            value: the kind asked for, if known: when it is a built-in (or fixed) kind, the entry
                points are not read (that costs about 0.1 s).
        """
        if value is not None and not builtins_only and value in self.names():
            builtins_only = True
        key = (self, builtins_only)
        if memo is not None and key in memo:
            return memo[key]
        out = {v.name: v for v in self.fixed}
        for kind, cls in self.classes(memo, builtins_only).items():
            doc = getattr(cls, "scenario_doc", "") or doc_line(cls)
            fields = schema_fields(cls, unit=self.unit, channel_default=self.channel_default)
            out[kind] = Variant(kind, doc, fields)
        if memo is not None:
            memo[key] = out
        return out

    def names(self, value: str | None = None) -> tuple[str, ...]:
        """The kind names: the built-ins; with a ``value`` that is not built in, the entry points too."""
        names = (*(v.name for v in self.fixed), *_builtin_kinds(self.family, self.slot))
        if value is None or value in names:
            return names
        return (*(v.name for v in self.fixed), *self.classes())


@functools.cache
def _builtin_kinds(family: str, slot: str | None) -> tuple[str, ...]:
    """The built-in kinds of a family's slot, in order (registered in code: read once per process)."""
    return tuple(family_registry(family, None, builtins_only=True).classes(slot))


def _kind_field(variants: RegistryVariants, default: Any, doc: str) -> Field:
    return Field("kind", "str", default, "", doc, choices_from=variants.names)


# ------------------------------------------------------------------------------------------
# references: one table per channel, the same kinds with the channel's unit


def _reference_table(name: str, unit: str, doc: str, default_kind: str, default_value: float) -> Table:
    # the kinds are the registered signals (auv_env.sim.references: Constant, Step, Ramp, Sine, Waypoints)
    none = Variant(
        "none",
        "no reference: the initial value is held (depth: initial depth; heading: "
        "initial yaw; speed: initial u)",
    )
    variants = RegistryVariants("reference", None, (none,), unit=unit, channel_default=default_value)
    return Table(
        name,
        doc,
        fields=(_kind_field(variants, default_kind, "kind of reference"),),
        discriminator="kind",
        variants=variants,
    )


REFERENCE = Table(
    "reference",
    "Set points the controllers track (auv_env.sim.references).",
    children=(
        _reference_table("depth", "m", "Depth reference z_d (NED, positive down).", "constant", 5.0),
        _reference_table(
            "heading", "rad", "Heading reference psi_d (from north, positive towards east).", "none", 0.0
        ),
        _reference_table("speed", "m/s", "Surge speed reference u_d.", "none", _VEHICLE.trim_speed),
    ),
)

# ------------------------------------------------------------------------------------------
# disturbances (auv_env.sim.disturbances)


def _paper_harmonics() -> dict[str, list[float]]:

    return {k: list(v) for k, v in TERMS.items()}


#: the paper's D_out as sines (auv_env.sim.disturbances.PAPER_HARMONICS, as lists)
PAPER_HARMONICS = _paper_harmonics()


def _disturbance_table(slot: str, doc: str, kind_doc: str, none: Variant) -> Table:
    variants = RegistryVariants("disturbance", slot, (none,))
    return Table(
        slot,
        doc,
        fields=(_kind_field(variants, "none", kind_doc),),
        discriminator="kind",
        variants=variants,
    )


D_OUT = _disturbance_table(
    "d_out",
    "External pitch moment D_out about body y (the paper's eq. 1), acting in t_start <= t < t_end.",
    "kind of pitch disturbance",
    Variant("none", "no pitch disturbance"),
)

CURRENT = _disturbance_table(
    "current",
    "Water current in NED; every hydrodynamic term of the 6-DOF plant uses the velocity relative to it "
    "(the reduced plant ignores it).",
    "kind of current",
    Variant("none", "still water"),
)

# ---- the sea (issue 11): waves (auv_env.sim.waves), applied by the plugin at every integrator stage
WAVES = _disturbance_table(
    "waves",
    "Ocean waves (mujoco6dof only, needs `environment.surface = true`): linear (Airy) waves, over "
    "deep water or, with `environment.floor_depth`, over water of that depth (omega^2 = g k tanh(k h), "
    "cosh/sinh depth profiles; exp(-k z) in deep water); their orbital velocity enters every "
    "hydrodynamic term as a "
    "relative velocity and their acceleration gives the Froude-Krylov and added-mass forces, "
    "evaluated at the vehicle's position at every integrator stage (auv_env/sim/waves.py).",
    "kind of sea: `regular` one Airy wave; `irregular` a seeded set of components of a spectrum",
    Variant("none", "calm water"),
)
# ---- end of the sea (waves)

DISTURBANCE = Table(
    "disturbance", "Exogenous inputs acting on the plant (they add).", children=(D_OUT, CURRENT, WAVES)
)

_NOISE_VARIANTS = RegistryVariants("sensor", "noise", (Variant("none", "perfect measurements"),))

NOISE = Table(
    "noise",
    "Measurement noise added to what the controller sees (after the sensors), drawn from the run's seed.",
    fields=(_kind_field(_NOISE_VARIANTS, "none", "kind of noise"),),
    discriminator="kind",
    variants=_NOISE_VARIANTS,
)


def _sensor_slot(slot: str, doc: str) -> Table:
    ideal = Variant("ideal", "the true state: a perfect measurement")
    variants = RegistryVariants("sensor", slot, (ideal,))
    return Table(
        slot,
        doc,
        fields=(_kind_field(variants, "ideal", "kind of sensor (`ideal`: the true state)"),),
        discriminator="kind",
        variants=variants,
    )


SENSORS = Table(
    "sensors",
    "The sensors that fill the measurement (auv_env/sim/sensors.py): each slot is `ideal` (the true "
    "state) unless a sensor is chosen. A sensor reads the truth (MuJoCo's own sensors on the "
    "6-DOF plant, the true state on the reduced one) and applies a first-order lag `tau`, a "
    "`bias`, white `noise` and a `sample_rate` with hold, each drawn from its own generator of the "
    "run's seed; `[noise]` is added after it.",
    children=(
        _sensor_slot("depth", "Depth and depth rate (`pressure`: a pressure sensor)."),
        _sensor_slot("attitude", "Roll, pitch, yaw and body rates p, q, r (`imu`)."),
        _sensor_slot("velocity", "Body velocities u, v, w (`dvl`: a Doppler velocity log)."),
    ),
)

# ------------------------------------------------------------------------------------------
# plant, actuators, initial state


def overridable_keys() -> dict[str, str]:
    """The coefficient names ``plant.overrides`` accepts, and their type."""
    return {k: t for k, t in vehicle_keys().items() if k not in NOT_OVERRIDABLE}


@functools.cache
def vehicle_keys() -> dict[str, str]:
    """The vehicle's coefficient names (the plugin config keys) and their type (float or str)."""
    p = load_vehicle_params()
    keys = {k: "float" for k in p.coef}
    keys.update({k: "str" for k in p.strings})
    return keys


#: model-file keys that ``plant.overrides`` refuses: the fin keys have their own table, and the
#: actuator names tie the plugin to the model's actuators
NOT_OVERRIDABLE = {
    "fin_limit": "; set actuators.fin_limit instead",
    "fin_tau": "; set actuators.fin_tau instead",
    "fin_rate": "; set actuators.fin_rate instead",
    "stern_actuator": " (it names a model actuator)",
    "rudder_actuator": " (it names a model actuator)",
    "thrust_actuator": " (it names a model actuator)",
    "surface": "; set environment.surface instead",
    "waves": "; set disturbance.waves instead",
}


def check_override(key: str, value: Any) -> Any:
    """Validates one ``plant.overrides`` entry against the vehicle's coefficient names.

    Raises:
        KeyError: not a coefficient of the vehicle (the message holds a did-you-mean).
        FieldError: a numeric coefficient given a non-number, or a text one a non-string.
    """
    keys = vehicle_keys()
    if key in NOT_OVERRIDABLE:
        raise KeyError(f" cannot be overridden{NOT_OVERRIDABLE[key]}")
    if key not in keys:
        raise KeyError(suggestion_text(key, overridable_keys()))
    if keys[key] == "str":
        return Field(key, "str").check(value)
    return Field(key, "float").check(value)


def suggestion_text(key: str, candidates: typing.Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""``."""
    cands = list(candidates)

    def split(x: str) -> tuple[str, str]:
        head, _, tail = x.rpartition(".")
        return head, tail

    head, last = split(key)
    # a candidate that extends what was typed ("atsmc" -> "atsmc_ndo") beats a closer-looking one
    extended = [c for c in cands if len(last) >= 3 and split(c)[0] == head and split(c)[1].startswith(last)]
    if extended:
        return f"; did you mean '{min(extended, key=len)}'?"
    close = difflib.get_close_matches(key, cands, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def _plant_kind_doc() -> str:

    return "; ".join(f"`{c.kind}`: {c.scenario_doc}" for c in BUILTINS)


#: the plant kinds (auv_env.plants.kinds): validated against the registry, not a discriminator (every
#: kind has the same keys)
PLANT_KINDS = RegistryVariants("plant")

PLANT = Table(
    "plant",
    "The vehicle model.",
    fields=(
        Field("kind", "str", REQUIRED, "", _plant_kind_doc(), choices_from=PLANT_KINDS.names),
        Field(
            "vehicle",
            "str",
            DEFAULT_VEHICLE,
            "",
            "the vehicle: a folder of models/ by name, or a vehicle folder (a descriptor vehicle.toml "
            "and its MJCF) by path, relative to the scenario file's folder. The defaults shown here "
            "are the default vehicle's; with another vehicle, actuators.fin_limit, initial.nu (its trim "
            "speed), plant.surge_speed (its trim speed), a speed reference's value, the controllers' "
            "delta_max and thrust and a speed PI's thrust limits default to that vehicle's",
        ),
        Field(
            "timestep",
            "float",
            0.01,
            "s",
            "physics step; every controller's sample_time must be a whole multiple of it. Not stated: "
            "the plant kind's default (mujoco6dof 0.01, reduced3 0.005), or the largest of 0.005, 0.002 "
            "and 0.001 that divides every controller's sample_time",
            low=0.0,
            high=0.1,
            low_open=True,
        ),
        Field(
            "integrator",
            "str",
            "RK4",
            "",
            "MuJoCo integrator (mujoco6dof; reduced3 always uses RK4)",
            choices=("RK4", "Euler", "implicit", "implicitfast"),
        ),
        Field(
            "surge_speed",
            "float",
            U_C,
            "m/s",
            "constant surge speed U_c of the reduced plant (reduced3 only)",
            low=0.0,
            low_open=True,
            high=10.0,
        ),
    ),
    children=(
        Table(
            "overrides",
            "Vehicle coefficients replacing those of models/remus100/remus100.xml, by plugin config key "
            "(e.g. `B = 302.0`, `M_qabsq = -150.0`); both plants use them.",
            mapping=True,
            mapping_check=check_override,
        ),
    ),
)

ACTUATORS = Table(
    "actuators",
    "Fin limits and servo dynamics (applied in the plant).",
    fields=(
        Field(
            "fin_limit",
            "float",
            _VEHICLE.fin_limit,
            "rad",
            f"stern-plane and rudder deflection limit ({math.degrees(_VEHICLE.fin_limit):.1f} deg = "
            f"{_VEHICLE.fin_limit!r} rad; inf: unlimited, as in the paper)",
            low=0.0,
            high=INF,
            low_open=True,
        ),
        Field(
            "fin_tau",
            "float",
            0.0,
            "s",
            "first-order lag time constant of the fins (0: none)",
            low=0.0,
            high=10.0,
        ),
        Field(
            "fin_rate", "float", INF, "rad/s", "fin rate limit (inf: none)", low=0.0, high=INF, low_open=True
        ),
    ),
)

INITIAL = Table(
    "initial",
    "Initial state at t = 0.",
    fields=(
        Field("position", "float[3]", [0.0, 0.0, 5.0], "m", "body-origin position (north, east, depth)"),
        Field(
            "euler",
            "float[3]",
            [0.0, 0.0, 0.0],
            "rad",
            "roll, pitch (nose up positive), yaw",
            low=-math.pi,
            high=math.pi,
        ),
        Field(
            "nu",
            "float[6]",
            list(_VEHICLE.trim_nu),
            "m/s, rad/s",
            "body velocities u, v, w [m/s] and rates p, q, r [rad/s]",
        ),
    ),
)

LOGGING = Table(
    "logging",
    "What is recorded.",
    fields=(
        Field(
            "hydro", "bool", True, "", "record the hydrodynamic force parts (`hydro.<part>.<axis>` columns)"
        ),
        Field("timeseries", "bool", True, "", "write timeseries.parquet (summary.json is always written)"),
        Field(
            "columns",
            "str[]",
            ["all"],
            "",
            "the column sets timeseries.parquet keeps (`t` and `run_id` always; `[]`: no file, the summary "
            "only; the sets' columns in docs/outputs.md)",
            choices=("all", *LOG_SETS),
        ),
        Field(
            "every",
            "int",
            1,
            "",
            "timeseries.parquet keeps every N-th control sample (metrics always use every sample)",
            low=1,
        ),
        Field(
            "dtype",
            "str",
            "float64",
            "",
            "storage type of the logged numbers in timeseries.parquet",
            choices=("float64", "float32"),
        ),
        Field("rerun", "bool", False, "", "also write a Rerun recording run.rrd (see docs/rerun.md)"),
        Field(
            "camera_rate",
            "float",
            0.0,
            "Hz",
            "camera frames per second in run.rrd (0: none)",
            low=0.0,
            high=100.0,
        ),
        Field(
            "camera_size",
            "str",
            "320x240",
            "px",
            "camera frame size in run.rrd, WIDTHxHEIGHT",
            pattern=r"[1-9][0-9]*x[1-9][0-9]*",
        ),
    ),
)

LIMITS = Table(
    "limits",
    "What a run may cost (execution policy: not part of the run id). A run past its wall-clock "
    "limit is recorded as failed (timeout) and the sweep goes on; a run whose estimated peak memory "
    "would not fit the memory limit is refused when the scenario is loaded.",
    fields=(
        Field(
            "run_timeout",
            "float",
            0.0,
            "s",
            "wall-clock limit of one run (0: 60 s plus 10 times its predicted wall time; "
            "`--run-timeout` overrides it)",
            low=0.0,
        ),
        Field(
            "memory",
            "float",
            0.0,
            "MiB",
            "memory a run may take at its peak, estimated for a process that holds its whole time "
            "series, as `auv run` does (0: half of this machine's memory)",
            low=0.0,
        ),
    ),
)

# ------------------------------------------------------------------------------------------
# controllers: variants from the registry


def _field_from_dataclass(f: dataclasses.Field, hints: dict[str, Any], doc: str) -> Field | None:
    """A schema field from one settings-dataclass field (None for types a scenario cannot hold).

    Unit and range come from the field's ``metadata`` (``unit``, ``low``, ``high``, ...) if it has
    them; otherwise the unit is the one in square brackets in its docstring entry. The controller's
    own ``validate`` checks the range either way.
    """
    meta = dict(f.metadata or {})
    hint = hints.get(f.name, f.type)
    names = {bool: "bool", int: "int", float: "float", str: "str"}
    typ = names.get(hint) or (str(hint) if str(hint) in names.values() else None)
    if typ is None:
        return None
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        default = REQUIRED
    if typ == "float" and isinstance(default, int) and not isinstance(default, bool):
        default = float(default)

    return Field(
        f.name,
        typ,
        default,
        meta.get("unit", unit_of(doc)),
        meta.get("doc", doc),
        low=meta.get("low"),
        high=meta.get("high"),
        low_open=bool(meta.get("low_open", False)),
        high_open=bool(meta.get("high_open", False)),
        choices=tuple(meta["choices"]) if meta.get("choices") else None,
        finite=False,  # the controller's own validate decides (e.g. delta_max = inf: unlimited)
    )


def controller_variant(name: str, doc: str, settings_cls: type | None, field_docs: dict[str, str]) -> Variant:
    """A controller's variant: one field per field of its settings dataclass."""
    fields: list[Field] = []
    if settings_cls is not None and dataclasses.is_dataclass(settings_cls):
        hints = typing.get_type_hints(settings_cls)
        for f in dataclasses.fields(settings_cls):
            if f.name in ("name", "depth", "heading", "speed"):
                continue  # reserved by the controller tables
            sf = _field_from_dataclass(f, hints, field_docs.get(f.name, ""))
            if sf is not None:
                fields.append(sf)
    return Variant(name, doc, tuple(fields))


def controller_variants() -> dict[str, Variant]:
    """Every registered controller (built-ins and entry points, read now) as a variant."""
    return {c.name: controller_variant(c.name, c.doc, c.settings, c.field_docs) for c in ctl.registered()}


def _slot_variants() -> dict[str, Variant]:
    return {"none": Variant("none", "no controller on this channel"), **controller_variants()}


def _root_variants() -> dict[str, Variant]:
    return {
        "composite": Variant("composite", "depth, heading and speed controllers from the sub-tables"),
        **controller_variants(),
    }


def _controller_slot(name: str, doc: str, default: Any) -> Table:
    return Table(
        name,
        doc,
        fields=(
            Field(
                "name", "str", default, "", "registered controller name (`auv list controllers`), or `none`"
            ),
        ),
        discriminator="name",
        variants=_slot_variants,
    )


CONTROLLER = Table(
    "controller",
    "The controller. Either one registered controller (`name` plus its parameters in this table), "
    "or a composite of `[controller.depth]`, `[controller.heading]` and `[controller.speed]`, each "
    "with its own `name` and parameters (a channel without a controller holds rudder 0 or the "
    "nominal thrust). Parameters default to the controller's own defaults; every controller has a "
    "`sample_time` [s], a whole multiple of plant.timestep, and the composite runs at the shortest.",
    fields=(
        Field(
            "name", "str", "composite", "", "a registered controller, or `composite` for the sub-tables below"
        ),
    ),
    children=(
        _controller_slot("depth", "Depth channel (stern plane) of a composite.", REQUIRED),
        _controller_slot("heading", "Heading channel (rudder) of a composite.", "none"),
        _controller_slot("speed", "Speed channel (thrust) of a composite.", "none"),
    ),
    discriminator="name",
    variants=_root_variants,
    children_variant="composite",
)

# ------------------------------------------------------------------------------------------
# verdict thresholds (auv_env.task.verdict): they judge a run, the simulation does not read them

VERDICT = Table(
    "verdict",
    "Thresholds of the run's verdict (`controlled`, `lost`, `surfaced`, `diverged`; see "
    "auv_env/task/verdict.py). A completed run is `lost` when, over t >= `t_start`, max |z - z_ref| exceeds "
    "`max_depth_error` or max |pitch| exceeds `max_pitch`.",
    fields=(
        Field(
            "t_start",
            "float",
            10.0,
            "s",
            "start of the judged window (the initial transient is not judged)",
            low=0.0,
        ),
        Field(
            "max_depth_error",
            "float",
            5.0,
            "m",
            "largest |z - z_ref| over t >= t_start of a controlled run",
            low=0.0,
            low_open=True,
        ),
        Field(
            "max_pitch",
            "float",
            1.0471975511965976,
            "rad",
            "largest |pitch| over t >= t_start of a controlled run (60 deg = 1.0472 rad)",
            low=0.0,
            high=math.pi,
            low_open=True,
        ),
    ),
)

# ------------------------------------------------------------------------------------------
# sweep (validated by auv_env.scenario.sweep)

SWEEP_FIELDS = (
    Field(
        "runs",
        "int",
        1,
        "",
        "Monte Carlo draws per grid point (with a `[sweep.random]` table)",
        low=1,
        high=1_000_000,
    ),
    Field("seed", "int", 0, "", "seed of the Monte Carlo draws", low=0),
    Field(
        "seeds",
        "str",
        "per_run",
        "",
        "`per_run`: each run's seed derived from the scenario seed and its "
        "swept values (stable, different per run); `common`: every run uses the scenario's `seed`",
        choices=("per_run", "common"),
    ),
)

SWEEP = Table(
    "sweep",
    "Turns the scenario into many runs: the Cartesian product of `[sweep.grid]` (key path -> list of "
    "values), times `runs` Monte Carlo draws of `[sweep.random]` (key path -> distribution). Key "
    'paths are quoted dotted keys, e.g. `"controller.depth.k1" = [1.0, 1.2]`; a list element is '
    '`key[i]`. Distributions: `{dist = "uniform", low, high}`, `{dist = "normal", mean, std}`, '
    '`{dist = "choice", values = [...]}`. Every run is validated like a file.',
    fields=SWEEP_FIELDS,
    custom=True,
)

# ---- the sea (issue 11): water surface and floor (auv_env.sim.environment)
ENVIRONMENT = Table(
    "environment",
    "The water around the vehicle (mujoco6dof; the reduced plant has no surface or floor). "
    "The still-water surface lies at NED depth 0.",
    fields=(
        Field(
            "surface",
            "bool",
            True,
            "",
            "a free surface at depth 0: the hull's buoyancy, added mass and damping follow its submerged "
            "volume (false: unbounded water)",
        ),
        Field(
            "floor_depth",
            "float",
            INF,
            "m",
            "depth of a rigid sea floor (MuJoCo contacts, friction from models/remus100/scene.xml); "
            "inf: none",
            low=0.0,
            high=INF,
            low_open=True,
        ),
        Field(
            "allow_surfacing",
            "bool",
            False,
            "",
            "whether the vehicle may leave the water (false: a run whose hull broaches gets the verdict "
            "`surfaced`)",
        ),
    ),
)
# ---- end of the sea (environment)

# ------------------------------------------------------------------------------------------
# the root

ROOT = Table(
    "",
    "A scenario: one closed-loop run (or, with a `[sweep]` table, many).",
    fields=(
        Field(
            "name",
            "str",
            "",
            "",
            "scenario name, the prefix of run ids and a folder name (default: the file name "
            "without .toml); letters, digits, `_`, `.`, `-`, not starting with `.`",
            pattern=r"([A-Za-z0-9_-][A-Za-z0-9_.-]{0,99})?",
        ),
        Field("description", "str", "", "", "free text (not part of the run id)"),
        Field("duration", "float", REQUIRED, "s", "simulated time", low=0.0, high=1e6, low_open=True),
        Field(
            "seed", "int", 0, "", "seed of the run's random processes (noise, Gauss-Markov current)", low=0
        ),
    ),
    children=(
        PLANT,
        ACTUATORS,
        INITIAL,
        REFERENCE,
        DISTURBANCE,
        ENVIRONMENT,
        SENSORS,
        NOISE,
        CONTROLLER,
        LOGGING,
        VERDICT,
        LIMITS,
        SWEEP,
    ),
)


__all__ = [
    "ACTUATORS",
    "CONTROLLER",
    "CURRENT",
    "DISTURBANCE",
    "D_OUT",
    "ENVIRONMENT",
    "FieldError",
    "INITIAL",
    "LIMITS",
    "LOGGING",
    "NOISE",
    "PAPER_HARMONICS",
    "PLANT",
    "REFERENCE",
    "ROOT",
    "RegistryVariants",
    "SENSORS",
    "SWEEP",
    "VERDICT",
    "WAVES",
    "check_override",
    "controller_variants",
    "family_registry",
    "suggestion_text",
    "vehicle_keys",
]
