"""The controllers' registry is the generic registry of parts (one duplicate check, one loader).

``controllers.registry.ControllerRegistry`` subclasses ``auv_env.core.registry.Registry``: controllers
are named by ``name``, listed sorted, and its errors are the generic ones' subclasses, with the
messages tests/test_registry.py pins.
"""

from __future__ import annotations

import pytest

from auv_env.core import registry as generic
from controllers import registry
from controllers.smc import Smc


def test_the_controller_registry_is_the_generic_one():
    assert issubclass(registry.ControllerRegistry, generic.Registry)
    assert issubclass(registry.ControllerRegistryError, generic.RegistryError)
    assert issubclass(registry.DuplicateControllerError, generic.DuplicateNameError)
    # no method of its own for lookup, duplicate check or entry-point loading
    for method in ("get", "_add", "names", "classes", "__contains__"):
        assert method not in vars(registry.ControllerRegistry), method
    reg = registry.default_registry()
    assert reg.family == "controller" and reg.group == registry.ENTRY_POINT_GROUP
    assert reg.names() == sorted(registry.BUILTINS)
    assert reg.classes()["smc"] is Smc and reg.key(Smc) == "smc"


def test_its_errors_keep_their_messages():
    reg = registry.ControllerRegistry()
    reg.add(Smc)
    with pytest.raises(registry.DuplicateControllerError) as e:
        reg.add(Smc)
    assert str(e.value) == "controller name 'smc' is taken: controllers.smc.Smc and controllers.smc.Smc"
    with pytest.raises(registry.ControllerRegistryError) as e:
        reg.get("smx")
    assert str(e.value) == "unknown controller 'smx'; did you mean 'smc'? Known: smc"
