"""The controller registry: built-ins, entry points, duplicates, helpful errors."""

import textwrap

import pytest

from auv_env.loop.runner import run_closed_loop
from auv_env.plants.reduced3 import Reduced3
from auv_env.sim.references import Constant
from controllers import SettingsError, available_controllers, make_controller
from controllers.base import Controller
from controllers.registry import (
    ENTRY_POINT_GROUP,
    ControllerRegistry,
    ControllerRegistryError,
    DuplicateControllerError,
    default_registry,
)

BUILTIN_NAMES = [
    "atsmc_ndo",
    "atsmc_ndo_sat",
    "constant",
    "heading_pd",
    "nmpc_depth",
    "nn_depth",
    "pid_depth",
    "policy",
    "smc",
    "speed_pi",
]


def _install_dist(tmp_path, monkeypatch, name, module_code, entry_points):
    """Writes an installed-looking distribution (module + dist-info) into a folder on sys.path."""
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(module_code))
    info = tmp_path / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points.items())
    )
    monkeypatch.syspath_prepend(str(tmp_path))


EXTERNAL = """
    import dataclasses
    from auv_env.core.contracts import Command
    from controllers.base import Controller, ControllerSettings, require

    @dataclasses.dataclass(frozen=True)
    class BangSettings(ControllerSettings):
        step: float = 0.1

        def validate(self):
            super().validate()
            require(self, "step", self.step > 0, "> 0 [rad]")

    class Bang(Controller):
        name = "bang"
        settings_class = BangSettings
        channels = frozenset({"delta_s"})

        def reset(self):
            pass

        def step(self, meas, ref):
            too_deep = meas.depth > ref.depth
            return Command(delta_s=-self.settings.step if too_deep else self.settings.step)

    NOT_A_CONTROLLER = 42
"""


def test_builtins_are_registered_by_name():
    assert available_controllers() == BUILTIN_NAMES
    for name in BUILTIN_NAMES:
        assert default_registry().get(name).name == name


def test_unknown_name_suggests_close_matches():
    with pytest.raises(ControllerRegistryError, match=r"did you mean 'atsmc_ndo'"):
        make_controller("atsmc-ndo")
    with pytest.raises(ControllerRegistryError, match=r"unknown controller 'zzz'.*Known: atsmc_ndo"):
        make_controller("zzz")


def test_bad_settings_through_the_registry_name_the_gain():
    with pytest.raises(SettingsError, match=r"\bk2\b"):
        make_controller("atsmc_ndo", k2=-3.0)
    with pytest.raises(SettingsError, match=r"unknown setting 'kp'"):
        make_controller("atsmc_ndo", kp=1.0)


def test_duplicate_names_are_refused():
    reg = ControllerRegistry()
    cls = default_registry().get("pid_depth")
    reg.add(cls)
    with pytest.raises(DuplicateControllerError, match="pid_depth"):
        reg.add(cls)
    with pytest.raises(TypeError):
        reg.add(int)  # type: ignore[arg-type]


def test_an_entry_point_controller_is_found_and_flies(tmp_path, monkeypatch):
    _install_dist(tmp_path, monkeypatch, "bang_ctrl", EXTERNAL, {"bang": "bang_ctrl:Bang"})
    assert "bang" in available_controllers()
    ctrl = make_controller("bang", step=0.05)
    assert isinstance(ctrl, Controller) and ctrl.settings.step == 0.05
    r = run_closed_loop(Reduced3(), ctrl, duration=20.0, depth_ref=Constant(6.0))
    assert r.status == "ok"
    assert abs(r.columns["z"][-1] - 6.0) < 0.1  # bang-bang on the stern plane does reach the depth
    with pytest.raises(SettingsError, match=r"\bstep\b"):
        make_controller("bang", step=-1.0)


def test_an_entry_point_that_repeats_a_builtin_name_is_refused(tmp_path, monkeypatch):
    _install_dist(tmp_path, monkeypatch, "clash_ctrl", EXTERNAL, {"smc": "clash_ctrl:Bang"})
    with pytest.raises(DuplicateControllerError, match=r"'smc'.*entry point 'clash_ctrl:Bang'"):
        default_registry()


def test_a_broken_entry_point_is_reported_when_used(tmp_path, monkeypatch):
    _install_dist(
        tmp_path,
        monkeypatch,
        "broken_ctrl",
        EXTERNAL,
        {"nothing": "broken_ctrl:NOT_A_CONTROLLER", "missing": "no_such_module_xyz:Thing"},
    )
    reg = default_registry()
    assert "pid_depth" in reg  # the others still work
    with pytest.raises(ControllerRegistryError, match="not a Controller subclass"):
        reg.get("nothing")
    with pytest.raises(ControllerRegistryError, match="failed to load"):
        reg.get("missing")


@pytest.mark.parametrize("name", ["atsmc_ndo", "atsmc_ndo_sat", "smc", "pid_depth", "heading_pd"])
@pytest.mark.parametrize("bad", [True, "0.2", 0.0, -0.1])
def test_every_command_limit_is_checked_the_same_way(name, bad):
    """delta_max: a positive number of radians or inf, with one message for every controller."""
    message = r"\.delta_max = .* is out of range: must be > 0 \[rad\] \(inf: unlimited\)"
    with pytest.raises(SettingsError, match=message):
        make_controller(name, delta_max=bad)
    assert make_controller(name, delta_max=float("inf")).settings.delta_max == float("inf")
