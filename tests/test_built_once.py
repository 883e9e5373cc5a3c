"""core.settings.built_once: a part's frozen settings made once for the same values, never for others."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from auv_env.core import settings as settings_lib
from auv_env.core.settings import BUILT_ONCE, SettingsError, built_once
from controllers.pid_depth import PidDepthSettings
from controllers.registry import default_registry


def test_equal_values_give_the_one_instance_and_other_values_their_own():
    a = PidDepthSettings.from_params(kp_z=0.3, ki_z=0.02)
    assert PidDepthSettings.from_params(kp_z=0.3, ki_z=0.02) is a
    # values an equality check would mix up: each its own settings, as a fresh build gives them
    cases = [{"kp_z": 0.3, "ki_z": 0.0}, {"kp_z": 0.3, "ki_z": -0.0}, {"kp_z": 1, "ki_z": 0.02}]
    cases += [{"kp_z": 1.0, "ki_z": 0.02}, {"kp_z": 0.3, "ki_z": 0.02, "sample_time": 0.01}]
    for params in cases:
        got = PidDepthSettings.from_params(**params)
        fresh = PidDepthSettings(**params)
        assert got == fresh and got is not a
        assert [repr(getattr(got, f.name)) for f in dataclasses.fields(got)] == [
            repr(getattr(fresh, f.name)) for f in dataclasses.fields(fresh)
        ]
    assert math.copysign(1.0, PidDepthSettings.from_params(kp_z=0.3, ki_z=-0.0).ki_z) == -1.0


def test_a_bad_value_raises_every_time_and_numpy_values_are_their_own():
    for _ in range(2):
        with pytest.raises(SettingsError, match="kp_z"):
            PidDepthSettings.from_params(kp_z=math.nan)
        with pytest.raises(SettingsError, match="unknown setting 'kq'"):
            PidDepthSettings.from_params(kq=1.0)
    # numpy values pickle as themselves: neither mixed up with a float of the same value nor with
    # another type of the same bytes (their buffers are alike)
    x = PidDepthSettings.from_params(kp_z=np.float64(0.3))
    assert type(x.kp_z) is np.float64 and PidDepthSettings.from_params(kp_z=0.3).kp_z.__class__ is float
    assert PidDepthSettings.from_params(kp_z=np.float64(0.3)) is x


def test_controllers_built_from_kept_settings_are_their_own_and_the_memo_is_bounded():
    reg = default_registry()
    one, two = (reg.make("pid_depth", kp_z=0.25) for _ in range(2))
    assert one is not two and one.settings is two.settings
    calls = []

    @dataclasses.dataclass(frozen=True)
    class Counted:
        v: float

        def __post_init__(self):
            calls.append(self.v)

    for i in range(BUILT_ONCE + 10):
        built_once(Counted, {"v": float(i)})
    assert len(settings_lib._BUILT) <= BUILT_ONCE and len(calls) == BUILT_ONCE + 10
    assert built_once(Counted, {"v": 3.0}) == Counted(3.0)  # made again after the memo was cleared
    with pytest.raises(SettingsError, match="unknown setting 'w' for Counted"):
        built_once(Counted, {"w": 1.0})
