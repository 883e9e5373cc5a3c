"""Registries of plants, references, disturbances and sensors: built-ins, entry points, the schema.

A third-party package registers each kind of part through its entry-point group (as controllers
do, tests/test_registry.py); the scenario schema then lists it, validates its typed settings and
builds it. Errors carry their key and value as data.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from auv_env.core.registry import GROUPS, DuplicateNameError, RegistryError
from auv_env.core.settings import SettingsError
from auv_env.plants import kinds as plant_kinds
from auv_env.scenario import ScenarioError, build, loads_scenario, schema
from auv_env.scenario.errors import Problem
from auv_env.sim import disturbances, references, sensors
from controllers import SettingsError as ControllerSettingsError
from controllers import make_controller
from tests.scenario_texts import REDUCED3_SINE_TRACKING

BASE = (
    'name = "third_party"\nduration = 2.0\n'
    + REDUCED3_SINE_TRACKING
    + '\n[controller.depth]\nname = "atsmc_ndo"\n'
)


def _install(tmp_path, monkeypatch, name, module_code, entry_points):
    """An installed-looking distribution: module + dist-info with entry points of several groups."""
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(module_code))
    info = tmp_path / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    text = "".join(
        f"[{GROUPS[family]}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items())
        for family, eps in entry_points.items()
    )
    (info / "entry_points.txt").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))


THIRD_PARTY = """
    import dataclasses
    import math

    import numpy as np

    from auv_env.sim.disturbances import ConstantMoment, DisturbanceKind
    from auv_env.plants.kinds import Reduced3Kind
    from auv_env.sim.references import RefValue, Signal
    from auv_env.sim.sensors import SensorKind
    from auv_env.core.settings import setting

    class FastReduced(Reduced3Kind):
        '''The reduced plant flying 5 % faster than plant.surge_speed.'''
        kind = "fast_reduced"
        scenario_doc = "the reduced model 5 % above the surge speed"

        @classmethod
        def make(cls, settings):
            return super().make(dataclasses.replace(settings, surge_speed=1.05 * settings.surge_speed))

    @dataclasses.dataclass(frozen=True)
    class Chirp(Signal):
        '''A linear chirp.'''
        kind = "chirp"
        scenario_doc = "offset + amplitude sin(pi rate t^2)"
        offset: float = setting(unit="{unit}", doc="mean value")
        amplitude: float = setting(1.0, unit="{unit}", doc="amplitude", low=0.0)
        rate: float = setting(0.01, unit="1/s^2", doc="frequency slope", low=0.0)

        def at(self, t):
            x = math.pi * self.rate * t * t
            return RefValue(self.offset + self.amplitude * math.sin(x))

    @dataclasses.dataclass(frozen=True)
    class Kick(DisturbanceKind):
        '''A constant moment from t_kick on.'''
        kind = "kick"
        slot = "d_out"
        scenario_doc = "a moment from t_kick on"
        moment: float = setting(5.0, unit="N m", doc="the moment")
        t_kick: float = setting(1.0, unit="s", doc="when it starts", low=0.0)

        def build(self):
            return ConstantMoment(self.moment, t_start=self.t_kick)

    @dataclasses.dataclass(frozen=True)
    class Quantized(SensorKind):
        '''A depth gauge that rounds to a step.'''
        kind = "quantized"
        slot = "depth"
        scenario_doc = "depth rounded to `step`"
        step: float = setting(0.1, unit="m", doc="resolution", low=0.0, low_open=True)

        def noise_std(self):
            return np.zeros(2)

        def bias_vector(self):
            return np.zeros(2)

        def read(self, meas, mujoco):
            x = super().read(meas, mujoco)
            return np.array([round(x[0] / self.step) * self.step, x[1]])
"""

ENTRY_POINTS = {
    "plant": {"fast_reduced": "tp_parts:FastReduced"},
    "reference": {"chirp": "tp_parts:Chirp"},
    "disturbance": {"d_out.kick": "tp_parts:Kick"},
    "sensor": {"depth.quantized": "tp_parts:Quantized"},
}


def test_builtins_by_name():
    assert plant_kinds.registry().names() == ["reduced3", "mujoco6dof"]
    assert references.registry().names() == ["constant", "step", "ramp", "sine", "waypoints"]
    assert disturbances.registry().names() == [
        "d_out.paper",
        "d_out.harmonics",
        "d_out.constant",
        "current.constant",
        "current.gauss_markov",
        "waves.regular",
        "waves.irregular",
    ]
    assert sensors.registry().names() == ["depth.pressure", "attitude.imu", "velocity.dvl", "noise.gaussian"]
    assert references.registry().get("sine") is references.Sine
    assert disturbances.registry().kind("gauss_markov", "current") is disturbances.GaussMarkovCurrentKind
    with pytest.raises(RegistryError, match=r"unknown reference 'sin'; did you mean 'sine'\?"):
        references.registry().get("sin")


def test_build_is_a_registry_lookup_with_typed_settings():
    assert build.make_signal({"kind": "step", "before": 1.0, "after": 2.0, "t_step": 3.0}) == references.Step(
        1.0, 2.0, 3.0
    )
    src = build.make_disturbance(
        {"disturbance": {"d_out": {"kind": "constant", "d_out": 4.0, "t_start": 0.0, "t_end": 1.0},
                         "current": {"kind": "constant", "ned": [0.1, 0.0, 0.0]}}}
    )  # fmt: skip
    d = src.at(0.5)
    assert (d.d_out, d.current_ned) == (4.0, (0.1, 0.0, 0.0))
    # the settings are validated from their own metadata, and name the key as data
    with pytest.raises(SettingsError) as err:
        disturbances.GaussMarkovCurrentKind(tau=0.0)
    assert (err.value.key, err.value.value, err.value.owner) == ("tau", 0.0, "GaussMarkovCurrentKind")
    assert str(err.value) == "GaussMarkovCurrentKind.tau = 0.0: out of range: must be in (0, inf) s"
    with pytest.raises(SettingsError) as err:
        sensors.Dvl.from_params(nosie=[0.1, 0.1, 0.1])
    assert err.value.key == "nosie" and "unknown setting 'nosie'" in str(err.value)


def test_third_party_parts_register_by_entry_point_and_fly(tmp_path, monkeypatch):
    _install(tmp_path, monkeypatch, "tp_parts", THIRD_PARTY, ENTRY_POINTS)
    assert "fast_reduced" in plant_kinds.registry()
    assert "chirp" in references.registry() and "d_out.kick" in disturbances.registry()
    assert "depth.quantized" in sensors.registry()
    # the schema lists them with their settings
    assert "chirp" in schema.REFERENCE.child("depth").get_variants({})
    kick = schema.D_OUT.get_variants({})["kick"]
    assert [(f.name, f.unit, f.default) for f in kick.fields] == [
        ("moment", "N m", 5.0),
        ("t_kick", "s", 1.0),
    ]
    assert "quantized" in schema.SENSORS.child("depth").get_variants({})
    assert "fast_reduced" in schema.PLANT_KINDS.names("fast_reduced")
    text = BASE.replace('kind = "reduced3"', 'kind = "fast_reduced"').replace(
        'kind = "sine"', 'kind = "chirp"'
    )
    text = text.replace("period = 20.0\n", "")
    text += (
        '[disturbance.d_out]\nkind = "kick"\nmoment = 2.0\n[sensors.depth]\nkind = "quantized"\nstep = 0.5\n'
    )
    sc = loads_scenario(text)
    assert sc.settings["reference"]["depth"] == {
        "kind": "chirp",
        "offset": 5.0,
        "amplitude": 1.5,
        "rate": 0.01,
    }
    objs = build.make_run(sc.settings)
    assert objs.plant.U_c == pytest.approx(1.05 * sc.settings["plant"]["surge_speed"])
    assert type(objs.depth_ref).__name__ == "Chirp" and objs.disturbance.at(1.5).d_out == 2.0
    truth = sensors.Measurement(0.0, 4.3, 0.1, *([0.0] * 9))
    objs.sensors.reset(None, 0)
    assert objs.sensors.measure(objs.plant, truth).depth == 4.5
    result = build.run(loads_scenario(text.replace("step = 0.5", "step = 0.001")).settings)
    assert result.status == "ok" and abs(result.columns["z"][-1] - 5.0) < 1.0
    # typed settings checked like the built-ins', with the key path
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text.replace("step = 0.5", "step = -0.5"), "tp.toml")
    assert err.value.problems == ["tp.toml: sensors.depth.step = -0.5: out of range: must be > 0 m"]
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text.replace("moment = 2.0", "momnet = 2.0"), "tp.toml")
    assert err.value.problems == [
        "tp.toml: unknown key 'disturbance.d_out.momnet' (= 2.0) for kind \"kick\"; did you mean "
        "'disturbance.d_out.moment'?"
    ]


def test_an_entry_point_repeating_a_builtin_is_refused(tmp_path, monkeypatch):
    _install(tmp_path, monkeypatch, "tp_clash", THIRD_PARTY, {"reference": {"sine": "tp_clash:Chirp"}})
    with pytest.raises(
        DuplicateNameError, match=r"reference name 'sine' is taken: .*entry point 'tp_clash:Chirp'"
    ):
        references.registry()


def test_a_slotted_entry_point_must_be_named_slot_dot_kind(tmp_path, monkeypatch):
    _install(tmp_path, monkeypatch, "tp_slot", THIRD_PARTY, {"disturbance": {"current.kick": "tp_slot:Kick"}})
    with pytest.raises(RegistryError, match=r"is 'd_out.kick': an entry point's name must be <slot>.<kind>"):
        disturbances.registry().get("current.kick")


def test_errors_carry_their_key_and_value_as_data():
    text = BASE + "k1 = -1.0\n"
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text, "x.toml")
    (p,) = err.value.problems
    assert p == "x.toml: controller.depth.k1 = -1.0: out of range: must be > 0"
    assert isinstance(p, Problem) and (p.source, p.key, p.value) == ("x.toml", "controller.depth.k1", -1.0)
    assert err.value.keys == ["controller.depth.k1"]
    # the controller's SettingsError names its setting as data (load.py reads it, not the text)
    with pytest.raises(ControllerSettingsError) as info:
        make_controller("atsmc_ndo", k1=-1.0)
    assert (info.value.key, info.value.value, info.value.must) == ("k1", -1.0, "> 0")
    with pytest.raises(ScenarioError) as err:
        loads_scenario(BASE.replace('kind = "reduced3"', 'kind = "reduce3"'), "x.toml")
    (p,) = err.value.problems
    assert (p.key, p.value) == ("plant.kind", "reduce3")
    assert (
        p
        == 'x.toml: plant.kind = "reduce3": must be one of "reduced3", "mujoco6dof"; did you mean "reduced3"?'
    )


def test_plant_capabilities_replace_name_checks():
    assert (plant_kinds.Reduced3Kind.fin_dynamics, plant_kinds.Mujoco6dofKind.fin_dynamics) == (False, True)
    assert plant_kinds.first_with("sea") == "mujoco6dof"
    assert plant_kinds.kind_of({"plant": {"kind": "reduced3"}}) is plant_kinds.Reduced3Kind


def test_the_engine_cannot_take_non_ideal_sensors_silently():
    sc = loads_scenario(BASE + '[sensors.depth]\nkind = "pressure"\n')
    with pytest.raises(build.SensorsNotIdealError):
        build.make_noise(sc.settings)
    assert build.make_noise(loads_scenario(BASE).settings) is None
    assert np.isfinite(build.run(sc.settings).columns["z"]).all()


def test_the_entry_point_groups_are_declared_in_pyproject():
    import pathlib
    import tomllib

    from controllers.registry import ENTRY_POINT_GROUP

    data = tomllib.loads((pathlib.Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert data["tool"]["auv_testbed"]["entry-point-groups"] == {"controller": ENTRY_POINT_GROUP, **GROUPS}


def test_the_guide_registry_example_runs():
    import pathlib
    import re

    guide = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "guide" / "vehicle.md").read_text()
    section = guide.split("## Sensors and registries of parts")[1].split("\n## ")[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    ns: dict = {}
    exec(compile(block.replace("print(", "(lambda *a: a)("), "docs/guide/vehicle.md", "exec"), ns)
    chirp = ns["Chirp"](offset=5.0, amplitude=2.0, rate=0.01)
    assert chirp.at(5.0).value == pytest.approx(5.0 + 2.0 * np.sin(np.pi * 0.25))
    toml_block = re.findall(r"```toml\n(.*?)```", section, flags=re.S)[0]
    sc = loads_scenario(BASE + toml_block)
    assert sc.settings["sensors"]["velocity"]["sample_rate"] == 5.0
