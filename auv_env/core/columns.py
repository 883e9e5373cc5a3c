"""The columns of a run's log: each one's name, unit, group and meaning, in one table.

Every column a run writes to ``timeseries.parquet`` is here, in the order the runner logs it:
the fixed columns (:data:`BASE`), then the controller's signals (``ctrl.<signal>``), the plant's
hydrodynamic parts (``hydro.<part>.<axis>``), the sea's ``env.*`` columns (plants that model the
sea) and the assumption diagnostics ``diag.*`` (6-DOF runs). The runner takes its column order
from :data:`BASE_COLUMNS`, recordings take their panels, labels and units from :func:`plot_groups`
and :func:`lookup`, reports their axis labels, and ``docs/outputs.md`` its table
(:func:`markdown`; ``python -m auv_env.core.columns --write`` regenerates it, ``tests/test_columns.py``
checks it is current).

A run's file holds its ``run_id`` first (:data:`KEY`, written by the output pipeline, not the
runner), so the files of a sweep read as one table; ``logging.columns`` names the sets of
:data:`LOG_SETS` (:func:`log_set` gives a column's) to keep a file to what a study needs.

Frames and units as everywhere in the testbed: NED world (z depth, positive down), SNAME body axes
(x forward, y starboard, z down), SI units, angles in radians; ``-`` marks a dimensionless column.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
import sys

from auv_env.core.contracts import CHANNELS, STATE_NAMES
from auv_env.core.plugin import AXES, HYDRO_PARTS

__all__ = [
    "AXES",
    "AXIS_UNITS",
    "BASE",
    "BASE_COLUMNS",
    "DIAG",
    "ENV",
    "GROUPS",
    "HYDRO_PART_DOCS",
    "KEY",
    "LOG_SETS",
    "PATTERNS",
    "Column",
    "hydro_columns",
    "log_set",
    "lookup",
    "markdown",
    "plot_groups",
    "unit",
]


@dataclasses.dataclass(frozen=True)
class Column:
    """One logged column.

    Attributes:
        name: the column's name, or a pattern with ``<...>`` parts (``ctrl.<signal>``).
        unit: SI unit (``-``: dimensionless; ``""``: given by whoever names the column).
        group: the group it belongs to (a key of :data:`GROUPS`).
        description: what it holds, with its frame.
        label: its series label in plots when that is not ``"name [unit]"``.
    """

    name: str
    unit: str
    group: str
    description: str
    label: str = ""

    @property
    def plot_label(self) -> str:
        """The label of its series in a plot (``"name [unit]"`` unless :attr:`label` says otherwise)."""
        return self.label or (f"{self.name} [{self.unit}]" if self.unit else self.name)


#: column groups -> (what they hold, whether a recording draws them as one panel of fixed columns)
GROUPS: dict[str, tuple[str, bool]] = {
    "time": ("the run's id and the sample time", False),
    "position": ("horizontal position, NED", False),
    "depth": ("depth and its reference", True),
    "attitude": ("Euler angles and the heading reference", True),
    "velocity": ("body-axis velocities, depth rate and the speed reference", True),
    "rates": ("body-axis angular rates", True),
    "fins": ("fin deflections, applied and commanded", True),
    "thrust": ("propeller thrust, applied and commanded", True),
    "disturbance": ("the applied pitch-moment disturbance", True),
    "current": ("the water current, NED", True),
    "acceleration": ("body-axis accelerations", True),
    "controller": ("the controller's internal signals", False),
    "hydro": ("the plant's hydrodynamic force parts, body axes", False),
    "env": ("the sea: surface, waves, floor (plants that model the sea)", False),
    "diag": ("what the paper's assumptions leave out, measured on the run (6-DOF runs)", False),
}

#: what ``logging.columns`` may name: a set of columns -> what it holds (``t`` and ``run_id`` are in
#: every file); each column's set follows from its group (:func:`log_set`)
LOG_SETS: dict[str, str] = {
    "state": "position, attitude, body velocities and rates, their derivatives, the depth rate",
    "commands": "fins and thrust, applied and commanded",
    "references": "the depth, heading and speed references",
    "inputs": "the applied disturbance moment and the water current",
    "controller": "the controller's signals (`ctrl.*`)",
    "hydro": "the hydrodynamic force parts (`hydro.*`)",
    "env": "the sea's columns (`env.*`)",
    "diag": "the assumption diagnostics (`diag.*`)",
}
_SET_OF_GROUP = {
    "position": "state",
    "depth": "state",
    "attitude": "state",
    "velocity": "state",
    "rates": "state",
    "acceleration": "state",
    "fins": "commands",
    "thrust": "commands",
    "disturbance": "inputs",
    "current": "inputs",
    "controller": "controller",
    "hydro": "hydro",
    "env": "env",
    "diag": "diag",
}
_REFERENCES = ("z_ref", "psi_ref", "u_ref")

_STATE = {
    "x": ("m", "position", "north position of the body origin, NED"),
    "y": ("m", "position", "east position of the body origin, NED"),
    "z": ("m", "depth", "depth of the body origin, NED (positive down)"),
    "phi": ("rad", "attitude", "roll"),
    "theta": ("rad", "attitude", "pitch (positive nose up)"),
    "psi": ("rad", "attitude", "heading (yaw) from north"),
    "u": ("m/s", "velocity", "surge velocity, body x (forward)"),
    "v": ("m/s", "velocity", "sway velocity, body y (starboard)"),
    "w": ("m/s", "velocity", "heave velocity, body z (down)"),
    "p": ("rad/s", "rates", "roll rate, body x"),
    "q": ("rad/s", "rates", "pitch rate, body y"),
    "r": ("rad/s", "rates", "yaw rate, body z"),
}
_CHANNEL = {
    "delta_s": ("rad", "fins", "stern-plane deflection"),
    "delta_r": ("rad", "fins", "rudder deflection"),
    "thrust": ("N", "thrust", "propeller thrust"),
}
_ACCEL_UNIT = {"u": "m/s^2", "v": "m/s^2", "w": "m/s^2", "p": "rad/s^2", "q": "rad/s^2", "r": "rad/s^2"}

#: the fixed columns of every run, in the order the runner logs them
BASE: tuple[Column, ...] = (
    Column("t", "s", "time", "sample time t_k = k * control period"),
    *(Column(n, *_STATE[n], label=f"{n} (unwrapped) [rad]" if n == "psi" else "") for n in STATE_NAMES),
    *(
        Column(f"{n}_dot", _ACCEL_UNIT[n], "acceleration", f"time derivative of {n} (body axes)")
        for n in ("u", "v", "w", "p", "q", "r")
    ),
    Column("z_dot", "m/s", "velocity", "depth rate, NED"),
    *(
        Column(n, _CHANNEL[n][0], _CHANNEL[n][1], f"{_CHANNEL[n][2]} the plant applied over the period")
        for n in CHANNELS
    ),
    *(
        Column(f"{n}_cmd", _CHANNEL[n][0], _CHANNEL[n][1], f"{_CHANNEL[n][2]} the controller commanded")
        for n in CHANNELS
    ),
    Column("z_ref", "m", "depth", "depth reference, NED"),
    Column("psi_ref", "rad", "attitude", "heading reference", label="psi_ref (unwrapped) [rad]"),
    Column("u_ref", "m/s", "velocity", "surge speed reference"),
    Column(
        "d_out",
        "N m",
        "disturbance",
        "applied external pitch moment D_out (the paper's)",
        label="D_out [N m]",
    ),
    Column("current_n", "m/s", "current", "water current, north", label="north [m/s]"),
    Column("current_e", "m/s", "current", "water current, east", label="east [m/s]"),
    Column("current_d", "m/s", "current", "water current, down", label="down [m/s]"),
)
#: the names of :data:`BASE`, in order (the runner's fixed columns)
BASE_COLUMNS: tuple[str, ...] = tuple(c.name for c in BASE)

#: the unit of each body-axis component of a hydrodynamic part (forces X, Y, Z; moments K, M, N)
AXIS_UNITS: dict[str, str] = dict(zip(AXES, ("N", "N", "N", "N m", "N m", "N m"), strict=True))
#: what each hydrodynamic part is, for the plants that log them (6-DOF: the plugin's parts in its order,
#: then ``waves`` when the sea has waves; reduced3: damping, restoring, fins)
HYDRO_PART_DOCS: dict[str, str] = {
    "added_mass": "6-DOF: added-mass Coriolis and centripetal terms (Munk moment included)",
    "drag": "6-DOF: quadratic (cross-flow) drag",
    "lift": "6-DOF: body and fin lift (combined coefficients less their added-mass parts)",
    "fins": "control fins (reduced3: M_uu_ds U_c^2 delta_s, times I_yy - M_qdot)",
    "propulsion": "6-DOF: propeller thrust and roll torque",
    "hydrostatics": "6-DOF: weight at the centre of gravity, buoyancy at the centre of buoyancy",
    "transport": "6-DOF: transport term M_A [w x v; 0] of MuJoCo's world-frame linear velocity",
    "disturbance": "6-DOF: the external disturbance wrench (D_out in M)",
    "waves": "6-DOF with waves: Froude-Krylov and added-mass force of the wave acceleration",
    "damping": "reduced3: pitch damping M_uq U_c q + M_q|q| q |q|, times I_yy - M_qdot",
    "restoring": "reduced3: restoring moment -z_G W sin(theta) - x_G W cos(theta)",
}


def hydro_columns(parts: tuple[str, ...] | list[str] = HYDRO_PARTS) -> tuple[Column, ...]:
    """The ``hydro.<part>.<axis>`` columns of a plant's parts, in the runner's order (part by part)."""
    return tuple(
        Column(f"hydro.{p}.{ax}", AXIS_UNITS[ax], "hydro", f"{HYDRO_PART_DOCS.get(p, p)}: body-axis {ax}")
        for p in parts
        for ax in AXES
    )


#: the sea's columns (see :mod:`auv_env.sim.environment`), in order
ENV: tuple[Column, ...] = (
    Column("env.eta", "m", "env", "wave elevation upward at the vehicle's horizontal position"),
    Column("env.submerged_fraction", "-", "env", "submerged volume of the hull / whole hull volume"),
    Column(
        "env.hull_top",
        "m",
        "env",
        "height of the hull's highest point above the local surface (while the whole hull is deeper "
        "than the lowest possible trough: an upper bound of it, the hull's top plus the waves' summed "
        "amplitudes)",
    ),
    Column("env.broached", "-", "env", "1.0 while any part of the hull is above the local surface"),
    Column("env.floating", "-", "env", "1.0 while the vehicle floats (broached, positively buoyant)"),
    Column("env.floor_contact", "-", "env", "1.0 while the hull touches the sea floor"),
    Column("env.wave_n", "m/s", "env", "wave orbital velocity at the centre of buoyancy, north"),
    Column("env.wave_e", "m/s", "env", "wave orbital velocity at the centre of buoyancy, east"),
    Column("env.wave_d", "m/s", "env", "wave orbital velocity at the centre of buoyancy, down"),
)

#: the assumption diagnostics (see :mod:`auv_env.loop.diagnostics`), in the order a run's file holds them
DIAG: tuple[Column, ...] = (
    Column("diag.w", "m/s", "diag", "heave velocity (eq. 2 assumes 0)"),
    Column("diag.w_dot", "m/s^2", "diag", "heave acceleration (eq. 2: 0)"),
    Column("diag.u_error", "m/s", "diag", "u - U_c (eq. 2 assumes u = U_c)"),
    Column("diag.aoa", "rad", "diag", "angle of attack atan2(w, u)"),
    Column("diag.D1", "m/s", "diag", "D_1 = U_c (theta - sin theta), the paper's internal disturbance"),
    Column("diag.depth_rate_model", "m/s", "diag", "eq. 2's depth rate -U_c sin(theta)"),
    Column("diag.depth_rate_error", "m/s", "diag", "z' + U_c sin(theta)"),
    Column("diag.d_out_applied", "N m", "diag", "the D_out in effect for the row's q'"),
    Column("diag.q_dot_model", "rad/s^2", "diag", "right-hand side of eq. 2 with the applied fin and D_out"),
    Column("diag.pitch_residual", "rad/s^2", "diag", "measured q' minus diag.q_dot_model"),
    Column("diag.pitch_residual_moment", "N m", "diag", "the pitch residual times I_yy - M_qdot"),
    Column("diag.lumped_d_out", "N m", "diag", "D_out plus the residual moment (what an NDO on eq. 2 lumps)"),
    Column("diag.D_out_hat", "N m", "diag", "the controller's estimate of D_out, if it has one"),
    Column("diag.ndo_error", "N m", "diag", "D_out_hat - D_out (the applied one)"),
    Column("diag.ndo_lumped_error", "N m", "diag", "D_out_hat - lumped D_out"),
    Column("diag.fin_saturated", "-", "diag", "1.0 while the fin is at its limit or off its command"),
    Column("diag.fin_excess", "rad", "diag", "(unsaturated) command minus applied fin"),
    Column("diag.phi", "rad", "diag", "roll (the vertical-plane model assumes none)"),
)

#: columns whose names depend on the run: controller signals and hydrodynamic parts
PATTERNS: tuple[Column, ...] = (
    Column(
        "ctrl.<signal>",
        "",
        "controller",
        "the controller's signals (`Controller.signals()`), units as the controller documents",
    ),
    Column(
        "hydro.<part>.<axis>",
        "N, N m",
        "hydro",
        "force X, Y, Z [N] and moment K, M, N [N m] of each part, body axes",
    ),
)

#: the columns the output pipeline puts before the runner's, in every time-series file
KEY: tuple[Column, ...] = (
    Column(
        "run_id",
        "-",
        "time",
        "the run's id, the same in every row (a dictionary-encoded string): a sweep's files are one table",
    ),
)

_KNOWN = (*KEY, *BASE, *hydro_columns(tuple(HYDRO_PART_DOCS)), *ENV, *DIAG)
_BY_NAME: dict[str, Column] = {c.name: c for c in _KNOWN}
_HYDRO = re.compile(r"hydro\.([^.]+)\.([XYZKMN])")


def lookup(name: str) -> Column:
    """The table's entry for a column ``name`` (a controller signal gets its pattern's entry, named).

    Raises:
        KeyError: a name the table does not describe (the message names it).
    """
    if name in _BY_NAME:
        return _BY_NAME[name]
    m = _HYDRO.fullmatch(name)
    if m:
        part, ax = m.groups()
        return Column(name, AXIS_UNITS[ax], "hydro", f"{part}: body-axis {ax}")
    if name.startswith("ctrl.") and len(name) > len("ctrl."):
        return dataclasses.replace(PATTERNS[0], name=name)
    raise KeyError(f"column {name!r} is not in the column table (auv_env/core/columns.py)")


def log_set(name: str) -> str | None:
    """The set of :data:`LOG_SETS` column ``name`` belongs to (None: ``t`` and ``run_id``, always written).

    Raises:
        KeyError: a name the table does not describe (see :func:`lookup`).
    """
    if name in _REFERENCES:
        return "references"
    return _SET_OF_GROUP.get(lookup(name).group)


def unit(name: str) -> str:
    """The unit of column ``name`` (see :func:`lookup`)."""
    return lookup(name).unit


def plot_groups() -> dict[str, tuple[tuple[str, str], ...]]:
    """The panel groups of the fixed columns: group -> (column, series label) pairs, in table order."""
    return {
        g: tuple((c.name, c.plot_label) for c in BASE if c.group == g)
        for g, (_, panel) in GROUPS.items()
        if panel
    }


# ------------------------------------------------------------------------------------------------
# the generated table in docs/outputs.md

_BEGIN = "<!-- columns: generated by `python -m auv_env.core.columns --write`; do not edit by hand -->"
_END = "<!-- end of the generated columns -->"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _row(c: Column) -> str:
    return f"| `{c.name}` | {c.unit or '(its own)'} | {c.group} | {_cell(c.description)} |"


def markdown() -> str:
    """The column table as markdown (the generated part of ``docs/outputs.md``, markers included)."""
    head = ["| column | unit | group | what |", "|---|---|---|---|"]
    lines = [_BEGIN, "", "Fixed columns, in file order:", "", *head, *(_row(c) for c in (*KEY, *BASE)), ""]
    lines += [
        "Then, in this order: the controller's signals, the plant's hydrodynamic parts (six "
        "components each, part by part), the sea's and the diagnostics' columns:",
        "",
        *head,
    ]
    lines += [_row(PATTERNS[0]), _row(PATTERNS[1]), *(_row(c) for c in ENV), *(_row(c) for c in DIAG), ""]
    lines += [
        "Hydrodynamic parts (`hydro.<part>.<axis>`, axis one of "
        f"{', '.join(f'`{a}` [{u}]' for a, u in AXIS_UNITS.items())}):",
        "",
        "| part | what |",
        "|---|---|",
    ]
    lines += [*(f"| `{p}` | {_cell(d)} |" for p, d in HYDRO_PART_DOCS.items()), ""]
    lines += ["Groups:", "", "| group | what | logged with |", "|---|---|---|"]
    lines += [f"| {g} | {d} | {_SET_OF_GROUP.get(g, 'always')} |" for g, (d, _) in GROUPS.items()]
    lines += [
        "",
        "Sets `logging.columns` names (`t` and `run_id` are in every file; `z_ref`, `psi_ref` and "
        "`u_ref` belong to `references`, whatever their group):",
        "",
        "| set | what |",
        "|---|---|",
    ]
    lines += [f"| `{k}` | {_cell(d)} |" for k, d in LOG_SETS.items()]
    return "\n".join([*lines, "", _END])


def docs_path() -> pathlib.Path:
    """``docs/outputs.md`` of the repository."""
    return pathlib.Path(__file__).resolve().parents[2] / "docs" / "outputs.md"


def rewrite(text: str) -> str:
    """``text`` (docs/outputs.md) with its generated table replaced by :func:`markdown`."""
    before, rest = text.split(_BEGIN, 1)
    after = rest.split(_END, 1)[1]
    return before + markdown() + after


def main(argv: list[str] | None = None) -> int:
    """``--write``: rewrite the table in docs/outputs.md; otherwise print it."""
    argv = sys.argv[1:] if argv is None else argv
    if "--write" in argv:
        p = docs_path()
        p.write_text(rewrite(p.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"wrote {p}")
    else:
        print(markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
