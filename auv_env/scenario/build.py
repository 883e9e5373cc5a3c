"""From resolved scenario settings to the objects of a run, and the run itself.

Settings are those returned by :func:`auv_env.scenario.load.resolve` (every key present). The
objects are the testbed's own: a plant (:mod:`auv_env.plants`), a controller (through the
registry), reference signals (:mod:`auv_env.references`), disturbance sources and measurement
noise (:mod:`auv_env.disturbances`), and an :class:`~auv_env.contracts.InitialState`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

from auv_env import disturbances as dist_lib
from auv_env import references as ref_lib
from auv_env.contracts import InitialState
from auv_env.plants.base import Plant


def make_plant(settings: Mapping[str, Any]) -> Plant:
    """The plant of ``settings["plant"]`` with the actuator settings and vehicle overrides."""
    plant, act = settings["plant"], settings["actuators"]
    overrides = dict(plant["overrides"])
    if plant["kind"] == "mujoco6dof":
        from auv_env.plants.mujoco6dof import Mujoco6DOF

        env = settings.get("environment", {})
        floor = env.get("floor_depth", math.inf)
        return Mujoco6DOF(
            timestep=plant["timestep"],
            integrator=plant["integrator"],
            fin_limit=act["fin_limit"],
            fin_tau=act["fin_tau"],
            fin_rate=act["fin_rate"],
            overrides=overrides,
            scene=False,
            surface=bool(env.get("surface", True)),
            floor_depth=floor if math.isfinite(floor) else None,
            waves=make_waves(settings),
        )
    if plant["kind"] == "reduced3":
        from auv_env.plants.reduced3 import Reduced3
        from auv_env.vehicle import load_vehicle_params

        params = load_vehicle_params()
        if overrides:
            coef = dict(params.coef)
            strings = dict(params.strings)
            for k, v in overrides.items():
                (strings if isinstance(v, str) else coef)[k] = v
            params = dataclasses.replace(params, coef=coef, strings=strings)
        return Reduced3(
            timestep=plant["timestep"], U_c=plant["surge_speed"], fin_limit=act["fin_limit"], params=params
        )
    raise ValueError(f"unknown plant kind {plant['kind']!r}")


def make_waves(settings: Mapping[str, Any]) -> Any:
    """The wave field of ``disturbance.waves`` (None for kind ``none``)."""
    from auv_env import waves as waves_lib
    from auv_env.vehicle import load_vehicle_params

    w = settings["disturbance"].get("waves", {"kind": "none"})
    if w["kind"] == "none":
        return None
    g = load_vehicle_params().coef["g"]
    if w["kind"] == "regular":
        return waves_lib.regular(w["height"], w["period"], w["direction"], w["phase"], g=g)
    return waves_lib.irregular(
        w["height"],
        w["period"],
        spectrum=w["spectrum"],
        components=w["components"],
        direction=w["direction"],
        seed=w["seed"],
        gamma=w["gamma"],
        g=g,
    )


def make_signal(table: Mapping[str, Any]) -> ref_lib.Signal | None:
    """A reference signal from a resolved ``reference.<channel>`` table (None for kind ``none``)."""
    kind = table["kind"]
    params = {k: v for k, v in table.items() if k != "kind"}
    if kind == "none":
        return None
    classes = {
        "constant": ref_lib.Constant,
        "step": ref_lib.Step,
        "ramp": ref_lib.Ramp,
        "sine": ref_lib.Sine,
        "waypoints": ref_lib.Waypoints,
    }
    return classes[kind](**params)


def make_disturbance(settings: Mapping[str, Any]) -> dist_lib.DisturbanceSource | None:
    """The sum of the pitch-moment and current sources (None when both are ``none``)."""
    parts: list[dist_lib.DisturbanceSource] = []
    d = settings["disturbance"]["d_out"]
    if d["kind"] == "paper":
        parts.append(
            dist_lib.PitchMoment(
                dist_lib.PAPER_TERMS, t_start=d["t_start"], t_end=d["t_end"], scale=d["scale"]
            )
        )
    elif d["kind"] == "harmonics":
        terms = tuple(
            dist_lib.Harmonic(a, p, ph, "sin") for a, p, ph in zip(d["amplitudes"], d["periods"], d["phases"])
        )
        parts.append(dist_lib.PitchMoment(terms, t_start=d["t_start"], t_end=d["t_end"], scale=d["scale"]))
    elif d["kind"] == "constant":
        parts.append(dist_lib.ConstantMoment(d["d_out"], t_start=d["t_start"], t_end=d["t_end"]))
    c = settings["disturbance"]["current"]
    if c["kind"] == "constant":
        parts.append(dist_lib.ConstantCurrent(tuple(c["ned"])))
    elif c["kind"] == "gauss_markov":
        parts.append(dist_lib.GaussMarkovCurrent(mean=c["mean"], sigma=c["sigma"], tau=c["tau"]))
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    return dist_lib.DisturbanceSum(tuple(parts))


def make_noise(settings: Mapping[str, Any]) -> dist_lib.MeasurementNoise | None:
    """Measurement noise (None for kind ``none``)."""
    n = settings["noise"]
    if n["kind"] == "none":
        return None
    return dist_lib.MeasurementNoise(**{k: v for k, v in n.items() if k != "kind"})


def make_initial(settings: Mapping[str, Any]) -> InitialState:
    """The initial state."""
    i = settings["initial"]
    return InitialState(position_ned=tuple(i["position"]), euler=tuple(i["euler"]), nu=tuple(i["nu"]))


def make_controller(settings: Mapping[str, Any]) -> Any:
    """The controller (a composite, or one registered controller)."""
    from auv_env.scenario import controllers as ctl

    return ctl.make(settings["controller"], vehicle=ctl.vehicle_of(settings))


@dataclasses.dataclass
class RunObjects:
    """Everything a closed-loop run needs, built from settings."""

    plant: Plant
    controller: Any
    depth_ref: ref_lib.Signal
    heading_ref: ref_lib.Signal | None
    speed_ref: ref_lib.Signal | None
    disturbance: dist_lib.DisturbanceSource | None
    noise: dist_lib.MeasurementNoise | None
    initial: InitialState
    duration: float
    seed: int
    log_hydro: bool

    def run(self, progress: Callable[[float, float], None] | None = None, observer: Any = None) -> Any:
        """Runs these objects with :func:`auv_env.runner.run_closed_loop`; returns its ``RunResult``.

        Args:
            progress: passed to the runner: called with (simulated time done, duration) [s].
            observer: passed to the runner: called with each block of new rows.
        """
        from auv_env.runner import run_closed_loop

        return run_closed_loop(
            self.plant,
            self.controller,
            duration=self.duration,
            depth_ref=self.depth_ref,
            heading_ref=self.heading_ref,
            speed_ref=self.speed_ref,
            disturbance=self.disturbance,
            noise=self.noise,
            seed=self.seed,
            initial=self.initial,
            log_hydro=self.log_hydro,
            progress=progress,
            observer=observer,
        )


def make_run(settings: Mapping[str, Any]) -> RunObjects:
    """Builds every object of a run.

    Raises:
        ValueError: settings the objects refuse (e.g. a reference of kind ``none`` for depth).
    """
    refs = settings["reference"]
    depth_ref = make_signal(refs["depth"])
    if depth_ref is None:
        # no depth reference: hold the initial depth
        depth_ref = ref_lib.Constant(float(settings["initial"]["position"][2]))
    return RunObjects(
        plant=make_plant(settings),
        controller=make_controller(settings),
        depth_ref=depth_ref,
        heading_ref=make_signal(refs["heading"]),
        speed_ref=make_signal(refs["speed"]),
        disturbance=make_disturbance(settings),
        noise=make_noise(settings),
        initial=make_initial(settings),
        duration=float(settings["duration"]),
        seed=int(settings["seed"]),
        log_hydro=bool(settings["logging"]["hydro"]),
    )


def run(
    settings: Mapping[str, Any], progress: Callable[[float, float], None] | None = None, observer: Any = None
) -> Any:
    """Builds the run and executes it with :func:`auv_env.runner.run_closed_loop`.

    Args:
        settings: the resolved scenario.
        progress: passed to the runner: called with (simulated time done, duration) [s].
        observer: passed to the runner: called with each block of new rows (column -> array).

    Returns:
        The :class:`~auv_env.runner.RunResult`.
    """
    o = make_run(settings)
    result = o.run(progress, observer)
    if o.plant.kind == "mujoco6dof":  # diag.* columns: the paper's assumptions measured
        from auv_env import diagnostics, environment

        diagnostics.attach(result, settings)
        result.metrics.update(environment.event_metrics(result.columns))
    return result
