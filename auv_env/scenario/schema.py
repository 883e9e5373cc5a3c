"""Every key a scenario file may hold: type, unit, default, range and meaning.

This table is the single description of the scenario format. :mod:`auv_env.scenario.load`
validates files against it and :mod:`auv_env.scenario.docs` generates ``scenarios/README.md``
from it. Controller parameters come from the controllers' own settings dataclasses through the
registry (see :func:`controller_variants`), so a controller's gains are described in one place.

Frames and units are the paper's: NED world (z is depth, positive down), SNAME body axes, pitch
positive nose up, SI units, angles in radians.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import typing
from typing import Any

from auv_env.scenario.fields import REQUIRED, Field, FieldError, Table, Variant
from auv_env.vehicle import load_vehicle

#: the default vehicle: its trim speed and fin limit are the defaults below (read from its model file)
_VEHICLE = load_vehicle()

INF = math.inf

# ------------------------------------------------------------------------------------------
# references: one table per channel, the same kinds with the channel's unit


def _reference_table(name: str, unit: str, doc: str, default_kind: str, default_value: float) -> Table:
    # field names are those of auv_env.references (Constant, Step, Ramp, Sine, Waypoints)
    variants = {
        "none": Variant(
            "none",
            "no reference: the initial value is held (depth: initial depth; heading: "
            "initial yaw; speed: initial u)",
        ),
        "constant": Variant(
            "constant",
            "a constant set point",
            (Field("value", "float", default_value, unit, "the set point"),),
        ),
        "step": Variant(
            "step",
            "a step from `before` to `after` at `t_step`",
            (
                Field("before", "float", REQUIRED, unit, "value for t < t_step"),
                Field("after", "float", REQUIRED, unit, "value for t >= t_step"),
                Field("t_step", "float", 0.0, "s", "time of the step", low=0.0),
            ),
        ),
        "ramp": Variant(
            "ramp",
            "`start` until `t_start`, then changing at `rate` until `t_end`, then held",
            (
                Field("start", "float", REQUIRED, unit, "value before the ramp"),
                Field("rate", "float", REQUIRED, f"{unit}/s", "slope of the ramp"),
                Field("t_start", "float", 0.0, "s", "time the ramp starts", low=0.0),
                Field(
                    "t_end",
                    "float",
                    INF,
                    "s",
                    "time the ramp ends (inf: never; must be after t_start)",
                    low=0.0,
                    high=INF,
                    low_open=True,
                ),
            ),
        ),
        "sine": Variant(
            "sine",
            "`offset + amplitude sin(2 pi t / period + phase)`",
            (
                Field("offset", "float", REQUIRED, unit, "mean value"),
                Field("amplitude", "float", REQUIRED, unit, "amplitude"),
                Field(
                    "period",
                    "float",
                    REQUIRED,
                    "s",
                    "period",
                    low=0.0,
                    high=INF,
                    low_open=True,
                    high_open=True,
                ),
                Field("phase", "float", 0.0, "rad", "phase at t = 0"),
            ),
        ),
        "waypoints": Variant(
            "waypoints",
            "through (`times[i]`, `values[i]`), held before the first and after the last",
            (
                Field(
                    "times",
                    "float[]",
                    REQUIRED,
                    "s",
                    "strictly increasing times of the waypoints",
                    low=0.0,
                    min_len=1,
                ),
                Field("values", "float[]", REQUIRED, unit, "values at those times (one per time)", min_len=1),
                Field(
                    "shape",
                    "str",
                    "linear",
                    "",
                    "`linear` segments, or `smooth` (quintic: continuous first and second derivatives)",
                    choices=("linear", "smooth"),
                ),
            ),
        ),
    }
    return Table(
        name,
        doc,
        fields=(Field("kind", "str", default_kind, "", "kind of reference", choices=tuple(variants)),),
        discriminator="kind",
        variants=variants,
    )


REFERENCE = Table(
    "reference",
    "Set points the controllers track (auv_env.references).",
    children=(
        _reference_table("depth", "m", "Depth reference z_d (NED, positive down).", "constant", 5.0),
        _reference_table(
            "heading", "rad", "Heading reference psi_d (from north, positive towards east).", "none", 0.0
        ),
        _reference_table("speed", "m/s", "Surge speed reference u_d.", "none", _VEHICLE.trim_speed),
    ),
)

# ------------------------------------------------------------------------------------------
# disturbances (auv_env.disturbances)

#: the paper's D_out as sines: 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2)
#: = sum a_i sin(2 pi t / T_i + phi_i) with cos(x + pi/2) = sin(x + pi)
PAPER_HARMONICS = {
    "amplitudes": [20.0, 10.0, 6.0],
    "periods": [20.0, 30.0, 40.0],
    "phases": [0.0, 0.0, math.pi],
}

_WINDOW = (
    Field("t_start", "float", 20.0, "s", "the moment acts from this time on (inclusive)", low=0.0),
    Field("t_end", "float", 40.0, "s", "until this time (exclusive; inf: never stops)", low=0.0, high=INF),
)

D_OUT = Table(
    "d_out",
    "External pitch moment D_out about body y (the paper's eq. 1), acting in t_start <= t < t_end.",
    fields=(
        Field(
            "kind",
            "str",
            "none",
            "",
            "kind of pitch disturbance",
            choices=("none", "paper", "harmonics", "constant"),
        ),
    ),
    discriminator="kind",
    variants={
        "none": Variant("none", "no pitch disturbance"),
        "paper": Variant(
            "paper",
            "the paper's D_out = 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2) "
            "[N m], times `scale`",
            (Field("scale", "float", 1.0, "", "factor on the paper's amplitudes"),) + _WINDOW,
        ),
        "harmonics": Variant(
            "harmonics",
            "sum of amplitudes[i] sin(2 pi t / periods[i] + phases[i]) times "
            "`scale` (defaults: the paper's three terms)",
            (
                Field("amplitudes", "float[]", PAPER_HARMONICS["amplitudes"], "N m", "amplitudes", min_len=1),
                Field(
                    "periods",
                    "float[]",
                    PAPER_HARMONICS["periods"],
                    "s",
                    "periods",
                    low=0.0,
                    high=INF,
                    low_open=True,
                    high_open=True,
                    min_len=1,
                ),
                Field("phases", "float[]", PAPER_HARMONICS["phases"], "rad", "phases", min_len=1),
                Field("scale", "float", 1.0, "", "factor on every amplitude"),
            )
            + _WINDOW,
        ),
        "constant": Variant(
            "constant",
            "a constant moment",
            (Field("d_out", "float", REQUIRED, "N m", "the moment"),) + _WINDOW,
        ),
    },
)

CURRENT = Table(
    "current",
    "Water current in NED; every hydrodynamic term of the 6-DOF plant uses the velocity relative to it "
    "(the reduced plant ignores it).",
    fields=(
        Field("kind", "str", "none", "", "kind of current", choices=("none", "constant", "gauss_markov")),
    ),
    discriminator="kind",
    variants={
        "none": Variant("none", "still water"),
        "constant": Variant(
            "constant",
            "a uniform, steady current",
            (Field("ned", "float[3]", [0.0, 0.0, 0.0], "m/s", "current velocity (north, east, down)"),),
        ),
        "gauss_markov": Variant(
            "gauss_markov",
            "first-order Gauss-Markov process per NED axis around `mean`, drawn from the run's seed",
            (
                Field("mean", "float[3]", [0.0, 0.0, 0.0], "m/s", "mean current (north, east, down)"),
                Field(
                    "sigma",
                    "float[3]",
                    [0.05, 0.05, 0.0],
                    "m/s",
                    "stationary standard deviation per axis",
                    low=0.0,
                ),
                Field(
                    "tau",
                    "float",
                    60.0,
                    "s",
                    "correlation time",
                    low=0.0,
                    high=INF,
                    low_open=True,
                    high_open=True,
                ),
            ),
        ),
    },
)

# ---- the sea (issue 11): waves (auv_env.waves), applied by the plugin at every integrator stage
WAVES = Table(
    "waves",
    "Ocean waves (mujoco6dof only, needs `environment.surface = true`): linear deep-water (Airy) "
    "waves; their orbital velocity, decaying as exp(-k z), enters every hydrodynamic term as a "
    "relative velocity and their acceleration gives the Froude-Krylov and added-mass forces, "
    "evaluated at the vehicle's position at every integrator stage (auv_env/waves.py).",
    fields=(
        Field(
            "kind",
            "str",
            "none",
            "",
            "kind of sea: `regular` one Airy wave; `irregular` a seeded set of components of a spectrum",
            choices=("none", "regular", "irregular"),
        ),
    ),
    discriminator="kind",
    variants={
        "none": Variant("none", "calm water"),
        "regular": Variant(
            "regular",
            "one Airy wave of crest-to-trough `height` and `period`",
            (
                Field("height", "float", REQUIRED, "m", "wave height (crest to trough)", low=0.0, high=30.0),
                Field("period", "float", REQUIRED, "s", "wave period", low=0.5, high=30.0),
                Field("direction", "float", 0.0, "rad", "direction the waves travel toward (from north)"),
                Field("phase", "float", 0.0, "rad", "phase at t = 0 and the origin (crest there for 0)"),
            ),
        ),
        "irregular": Variant(
            "irregular",
            "long-crested irregular sea: `components` waves of a JONSWAP or Pierson-Moskowitz spectrum, "
            "random phases and frequencies in 0.5-3 times the peak frequency, drawn from `seed`",
            (
                Field("height", "float", REQUIRED, "m", "significant wave height H_s", low=0.0, high=30.0),
                Field("period", "float", REQUIRED, "s", "peak period T_p", low=0.5, high=30.0),
                Field(
                    "spectrum",
                    "str",
                    "jonswap",
                    "",
                    "wave spectrum (DNV-RP-C205 sec. 3.5.5)",
                    choices=("jonswap", "pierson_moskowitz"),
                ),
                Field("gamma", "float", 3.3, "", "JONSWAP peak enhancement factor", low=1.0, high=7.0),
                Field("components", "int", 32, "", "number of wave components", low=1, high=512),
                Field("direction", "float", 0.0, "rad", "direction the waves travel toward (from north)"),
                Field("seed", "int", 0, "", "seed of the components' phases and frequencies", low=0),
            ),
        ),
    },
)
# ---- end of the sea (waves)

DISTURBANCE = Table(
    "disturbance", "Exogenous inputs acting on the plant (they add).", children=(D_OUT, CURRENT, WAVES)
)

_NOISE_CHANNELS = (
    ("depth", "m"),
    ("depth_rate", "m/s"),
    ("phi", "rad"),
    ("theta", "rad"),
    ("psi", "rad"),
    ("u", "m/s"),
    ("v", "m/s"),
    ("w", "m/s"),
    ("p", "rad/s"),
    ("q", "rad/s"),
    ("r", "rad/s"),
)

NOISE = Table(
    "noise",
    "Measurement noise added to what the controller sees, drawn from the run's seed.",
    fields=(Field("kind", "str", "none", "", "kind of noise", choices=("none", "gaussian")),),
    discriminator="kind",
    variants={
        "none": Variant("none", "perfect measurements"),
        "gaussian": Variant(
            "gaussian",
            "white Gaussian noise, one standard deviation per measured quantity",
            tuple(
                Field(
                    ch, "float", 0.0, unit, f"standard deviation of {ch}", low=0.0, high=INF, high_open=True
                )
                for ch, unit in _NOISE_CHANNELS
            ),
        ),
    },
)

# ------------------------------------------------------------------------------------------
# plant, actuators, initial state


def overridable_keys() -> dict[str, str]:
    """The coefficient names ``plant.overrides`` accepts, and their type."""
    return {k: t for k, t in vehicle_keys().items() if k not in NOT_OVERRIDABLE}


@functools.cache
def vehicle_keys() -> dict[str, str]:
    """The vehicle's coefficient names (the plugin config keys) and their type (float or str)."""
    from auv_env.vehicle import load_vehicle_params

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


PLANT = Table(
    "plant",
    "The vehicle model.",
    fields=(
        Field(
            "kind",
            "str",
            REQUIRED,
            "",
            "`reduced3`: the paper's eq. (2) (z, theta, q at constant surge speed); "
            "`mujoco6dof`: the full 6-DOF MuJoCo model",
            choices=("reduced3", "mujoco6dof"),
        ),
        Field(
            "timestep",
            "float",
            0.005,
            "s",
            "physics step; every controller's sample_time must be a whole multiple of it",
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
            1.54,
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
    "limit is recorded as failed (timeout) and the sweep goes on; a run whose time series would "
    "not fit the memory limit is refused when the scenario is loaded.",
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
            "memory the run's in-memory time series may take (0: half of this machine's memory)",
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
    from auv_env.scenario.controllers import unit_of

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
    from auv_env.scenario import controllers as ctl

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
# verdict thresholds (auv_env.verdict): they judge a run, the simulation does not read them

VERDICT = Table(
    "verdict",
    "Thresholds of the run's verdict (`controlled`, `lost`, `surfaced`, `diverged`; see "
    "auv_env/verdict.py). A completed run is `lost` when, over t >= `t_start`, max |z - z_ref| exceeds "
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

# ---- the sea (issue 11): water surface and floor (auv_env.environment)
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
        PLANT, ACTUATORS, INITIAL, REFERENCE, DISTURBANCE, ENVIRONMENT, NOISE, CONTROLLER, LOGGING, VERDICT,
        LIMITS, SWEEP,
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
    "SWEEP",
    "VERDICT",
    "WAVES",
    "check_override",
    "controller_variants",
    "suggestion_text",
    "vehicle_keys",
]
