"""The stepping model: a plant's MJCF with only what its physics needs, the same numbers.

:func:`physics_model` is what the batch engine (:mod:`auv_env.plants.batched`) and the one-run
plant's fast stepping (:meth:`auv_env.plants.mujoco6dof.Mujoco6DOF.fast_stepping`) step; the state,
accelerations and plugin sensor block after ``mj_forward`` equal the plant's model's bit for bit
(tested in ``tests/test_mujoco_batch.py``). :func:`physics_model_with` takes a subset of the cuts
(:data:`CUTS`), for the breakdown in ``benchmarks/step_cost.py``.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from auv_env.sim import model as model_lib

if TYPE_CHECKING:  # annotations only: the plant module imports this one
    from auv_env.plants.mujoco6dof import Mujoco6DOF


def _turned(e) -> bool:  # noqa: ANN001
    return any(getattr(e, k, None) is not None for k in ("quat", "axisangle", "euler", "xyaxes", "zaxis"))


#: what :func:`physics_model` cuts (all by default; :func:`physics_model_with` takes a subset, for
#: ``benchmarks/step_cost.py``'s breakdown): ``fold`` the visual bodies, ``sensors`` all but the
#: plugin's, ``joint`` the actuators' site transmission, ``sites`` and ``geoms`` nothing refers to,
#: ``flags`` MuJoCo's stages that cannot act on the vehicle (constraints, actuation)
CUTS = ("fold", "sensors", "joint", "sites", "geoms", "flags")


def physics_model(plant: Mujoco6DOF) -> mujoco.MjModel:
    """The plant's model with only what its physics needs, for stepping (the same numbers).

    From a copy of the plant's MJCF: the welded, massless fin and propeller bodies are folded into
    the vehicle body (their sites kept where they were: no mass, no joint, nothing to integrate),
    and of MuJoCo's sensors only the plugin's is kept (it copies the parts the plugin computed for
    its force anyway; the others, an IMU or a depth sensor, are the sensor layer's, read on the
    one-run path). The command actuators (gain 0: the plugin reads their ``ctrl``) transmit to the
    free joint rather than to sites (no site Jacobian per stage); with a free surface the plugin is
    told the sites of the stern planes and the propeller by name (its ``fin_site`` and
    ``prop_site`` keys: their depth gives the wet fraction of the fins and the propeller,
    ``env.fin_wet``, ``env.prop_wet``). Sites and geoms that nothing reads are dropped (the geoms
    only where MuJoCo's contacts are off and the body's inertia does not come from them), and so
    are the stages of MuJoCo that cannot act on the vehicle, by its disable flags: the constraint
    solver (no contact, equality, limit or friction loss) and the actuation (zero gain and bias,
    no dynamics: the force is 0 whatever the control). The
    state vector (time, qpos, qvel, act, plugin state) and the control vector are those of the
    plant's model; the state, the accelerations, the body's rotation and the plugin sensor's block
    after ``mj_forward`` are those of the plant's model bit for bit (tested), so the batch steps
    this model and takes its end-of-period state read (:class:`MujocoBatch`) from it too.
    """
    return physics_model_with(plant, CUTS)


def physics_model_with(plant: Mujoco6DOF, cuts: Sequence[str]) -> mujoco.MjModel:
    """:func:`physics_model` with only the ``cuts`` named (a subset of :data:`CUTS`)."""
    m = plant.model
    root = copy.deepcopy(plant.mjcf_root)
    main = root.find("body", plant.physics.vehicle.body)
    surface = plant.vehicle.params.strings.get("surface", "on") != "off"
    config = model_lib.plugin_config(root)
    by_site: dict[str, list] = {}
    if "joint" in cuts:
        # the sites the plugin reads (the stern-plane and thrust actuators'), named in its config
        acts = {a.name: a for a in root.actuator.all_children()}
        for key, site_key in (("stern_actuator", "fin_site"), ("thrust_actuator", "prop_site")):
            act = acts.get(config[key].value) if key in config else None
            if surface and site_key not in config and act is not None and act.site is not None:
                root.extension.plugin[0].instance[0].add("config", key=site_key, value=act.site.name)
    for act in root.actuator.all_children():
        if "joint" in cuts or not surface:
            act.site = None
            act.joint = main.freejoint
        elif act.site is not None:
            by_site.setdefault(act.site.name, []).append(act)
    if "fold" in cuts:
        _fold(m, main, by_site)
    plugin_sensors = [e for e in root.sensor.all_children() if e.tag == "plugin"]
    if "sensors" in cuts:
        for e in root.sensor.all_children():
            if e.tag != "plugin":
                e.remove()
    if "sites" in cuts and "sensors" in cuts:
        used = {c.value for k, c in model_lib.plugin_config(root).items() if k in ("fin_site", "prop_site")}
        used |= {a.site.name for a in root.actuator.all_children() if a.site is not None}
        for body in (main, *main.find_all("body")):
            for site in list(body.site):
                if site.name not in used:
                    site.remove()
    contacts = not (m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT))
    if "geoms" in cuts and not contacts:
        for body in (main, *main.find_all("body")):
            for geom in list(body.geom):
                geom.remove()
    model = model_lib.compile_model(root)
    if "geoms" in cuts and not contacts and not _same_inertia(model, m, plant.physics.vehicle.body):
        return physics_model_with(plant, [c for c in cuts if c != "geoms"])  # the inertia came from geoms
    if not plugin_sensors:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    if "flags" in cuts:
        model.opt.disableflags |= idle_stages(model)
    return model


def _fold(m: mujoco.MjModel, main, by_site: dict[str, list]) -> None:  # noqa: ANN001
    """Folds the bare welded, massless, non-colliding child bodies of ``main`` into it (their sites kept)."""
    for child in list(main.body):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, child.name)
        geoms = range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b])
        if (
            m.body_mass[b] != 0
            or m.body_jntnum[b]
            or (m.body_parentid == b).any()
            or any(m.geom_contype[g] or m.geom_conaffinity[g] for g in geoms)
            or any(_turned(e) for e in (child, *child.site))
            or any(s.pos is not None and any(s.pos) for s in child.site)
        ):
            continue  # not a bare welded, massless, non-colliding body at rest orientation: kept
        sites, pos = [s.name for s in child.site], child.pos
        child.remove()
        for name in sites:  # at the body's origin, now on the vehicle body
            site = main.add("site", name=name, pos=pos)
            for act in by_site.get(name, ()):
                act.site = site


def _same_inertia(a: mujoco.MjModel, b: mujoco.MjModel, body: str) -> bool:
    """Whether the vehicle body has the same mass, inertia and inertial frame in both models."""
    i = mujoco.mj_name2id(a, mujoco.mjtObj.mjOBJ_BODY, body)
    j = mujoco.mj_name2id(b, mujoco.mjtObj.mjOBJ_BODY, body)
    fields = ("mass", "subtreemass", "inertia", "ipos", "iquat", "pos", "quat")
    return all(np.array_equal(getattr(a, f"body_{f}")[i], getattr(b, f"body_{f}")[j]) for f in fields)


def idle_stages(m: mujoco.MjModel) -> int:
    """The disable flags of MuJoCo's stages that cannot act on ``m``'s vehicle (see :func:`physics_model`)."""
    D = mujoco.mjtDisableBit
    out = 0
    no_constraint = (
        bool(m.opt.disableflags & int(D.mjDSBL_CONTACT))
        and m.neq == 0
        and not m.jnt_limited.any()
        and not (m.ntendon and (m.tendon_limited.any() or m.tendon_frictionloss.any()))
        and not m.dof_frictionloss.any()
        and m.nflex == 0
    )
    if no_constraint:
        out |= int(D.mjDSBL_CONSTRAINT)
    idle_actuators = (
        m.nu > 0
        and m.na == 0
        and not m.actuator_gainprm.any()
        and not m.actuator_biasprm.any()
        and (m.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE).all()
        and (m.actuator_plugin < 0).all()
    )
    if idle_actuators:
        out |= int(D.mjDSBL_ACTUATION)
    # not mjDSBL_SPRING with mjDSBL_DAMPER: both off, MuJoCo skips mj_passive's plugins too
    return out


def sensors_off(m: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``m`` with MuJoCo's sensors off (for stepping: the state read needs them at the end only)."""
    out = copy.copy(m)  # mj_copyModel
    out.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    return out
