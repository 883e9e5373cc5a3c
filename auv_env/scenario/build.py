"""From resolved scenario settings to the objects of a run, and the run itself.

Settings are those returned by :func:`auv_env.scenario.load.resolve` (every key present). Every
object is looked up by its kind in a registry and built from typed settings: the plant
(:mod:`auv_env.plants.kinds`), the controller (``controllers.registry``), reference signals
(:mod:`auv_env.sim.references`), disturbance sources and the wave field (:mod:`auv_env.sim.disturbances`),
the sensors and measurement noise (:mod:`auv_env.sim.sensors`), and an
:class:`~auv_env.core.contracts.InitialState`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from auv_env.core.contracts import InitialState
from auv_env.core.vehicle import vehicle_of
from auv_env.loop import diagnostics
from auv_env.loop.runner import run_closed_loop
from auv_env.plants import kinds as plant_kinds
from auv_env.plants.base import Plant
from auv_env.scenario import controllers as ctl
from auv_env.sim import disturbances as dist_lib
from auv_env.sim import environment
from auv_env.sim import references as ref_lib
from auv_env.sim import sensors as sensors_lib


def make_plant(settings: Mapping[str, Any]) -> Plant:
    """The plant of ``settings["plant"]``, its kind looked up in the plant registry.

    Built with the actuator settings, the environment, the wave field and the vehicle overrides.
    """
    kind = plant_kinds.kind_of(settings)
    waves = dist_lib.make_waves(settings) if kind.sea else None
    return kind.make(plant_kinds.PlantSettings.from_scenario(settings, waves))


def make_signal(table: Mapping[str, Any]) -> ref_lib.Signal | None:
    """A reference signal from a resolved ``reference.<channel>`` table (None for kind ``none``)."""
    return ref_lib.make(table)


def make_disturbance(settings: Mapping[str, Any]) -> dist_lib.DisturbanceSource | None:
    """The sum of the pitch-moment and current sources (None when both are ``none``)."""
    parts = [
        source
        for slot in ("d_out", "current")
        if (source := dist_lib.make(slot, settings["disturbance"][slot])) is not None
    ]
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    return dist_lib.DisturbanceSum(tuple(parts))


class SensorsNotIdealError(ValueError):
    """A caller asked for the white noise alone, but the scenario has non-ideal sensors."""


def make_noise(settings: Mapping[str, Any]) -> dist_lib.MeasurementNoise | None:
    """The white measurement noise of a run whose sensors are all ideal (None for kind ``none``).

    For callers that apply only the white noise to the true state (the batch engine).

    Raises:
        SensorsNotIdealError: a ``[sensors]`` slot is not ideal: such a caller would drop the
            sensors, so it must take the one-run path (:func:`make_sensors`, the runner).
    """
    sensing = make_sensors(settings)
    if sensing.sensors:
        raise SensorsNotIdealError(
            f"sensors {', '.join(sorted(sensing.sensors))} are not ideal: build them with make_sensors"
        )
    return sensing.noise


def make_sensors(settings: Mapping[str, Any]) -> sensors_lib.Sensing:
    """The sensor layer: the ``[sensors]`` slots (ideal when absent) and the ``[noise]`` table."""
    return sensors_lib.make(settings.get("sensors", {}), settings["noise"])


def make_initial(settings: Mapping[str, Any]) -> InitialState:
    """The initial state."""
    i = settings["initial"]
    return InitialState(position_ned=tuple(i["position"]), euler=tuple(i["euler"]), nu=tuple(i["nu"]))


def make_controller(settings: Mapping[str, Any], registry: Any = None) -> Any:
    """The controller (a composite, or one registered controller).

    Args:
        settings: the resolved scenario.
        registry: the controller registry to look the names up in (default: a fresh one, which
            reads the installed entry points; a batch of runs shares one).
    """
    return ctl.make(settings["controller"], registry=registry, vehicle=vehicle_of(settings))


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
    #: the sensor layer (None: every sensor ideal; ``noise`` is then the only measurement error)
    sensors: sensors_lib.Sensing | None = None

    def run(self, progress: Callable[[float, float], None] | None = None, observer: Any = None) -> Any:
        """Runs these objects with :func:`auv_env.loop.runner.run_closed_loop`; returns its ``RunResult``.

        Args:
            progress: passed to the runner: called with (simulated time done, duration) [s].
            observer: passed to the runner: called with each block of new rows.
        """
        return run_closed_loop(
            self.plant,
            self.controller,
            duration=self.duration,
            depth_ref=self.depth_ref,
            heading_ref=self.heading_ref,
            speed_ref=self.speed_ref,
            disturbance=self.disturbance,
            noise=self.noise,
            sensors=self.sensors,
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
    sensing = make_sensors(settings)
    return RunObjects(
        plant=make_plant(settings),
        controller=make_controller(settings),
        depth_ref=depth_ref,
        heading_ref=make_signal(refs["heading"]),
        speed_ref=make_signal(refs["speed"]),
        disturbance=make_disturbance(settings),
        noise=sensing.noise,
        initial=make_initial(settings),
        duration=float(settings["duration"]),
        seed=int(settings["seed"]),
        log_hydro=bool(settings["logging"]["hydro"]),
        sensors=sensing if sensing.sensors else None,
    )


def run(
    settings: Mapping[str, Any], progress: Callable[[float, float], None] | None = None, observer: Any = None
) -> Any:
    """Builds the run and executes it with :func:`auv_env.loop.runner.run_closed_loop`.

    Args:
        settings: the resolved scenario.
        progress: passed to the runner: called with (simulated time done, duration) [s].
        observer: passed to the runner: called with each block of new rows (column -> array).

    Returns:
        The :class:`~auv_env.loop.runner.RunResult`.
    """
    o = make_run(settings)
    result = o.run(progress, observer)
    if plant_kinds.kind_of(settings).assumption_diagnostics:  # diag.* columns: the paper's assumptions
        diagnostics.attach(result, settings)
        result.metrics.update(environment.event_metrics(result.columns))
    return result
