"""The batch engine's control periods in C for the shipped classical autopilot.

A batch of 6-DOF runs flown by ``pid_depth`` + ``heading_pd`` + ``speed_pi`` (the composite of the
REMUS-class autopilot, the shipped scenarios' default) with ideal sensors spends most of its Python
time in the per-period loop: the three controllers' numpy steps and the logs' rows, about as long
as MuJoCo's period at a batch of 64. :class:`NativeLoop` runs a stretch of periods of such a batch
in one call of the plugin library's ``auv_chunk_rows`` (``src/batch_loop.c``): per run and period
the measurement, the three controllers, the log rows and the period itself (``auv_advance_rows``),
with numpy's arithmetic in the same order, so every column, metric and file is the same bit for
bit as the Python loop's (tested in ``tests/test_native_loop.py``). The chunks, the inputs, the
files and the failures stay in :class:`auv_env.runs.engine._Batch`; any other batch (another
controller, a user's controller, non-ideal sensors, contacts, several models, rollout threads)
takes the Python loop. ``AUV_NATIVE_LOOP=0`` in the environment turns the C loop off.
"""

from __future__ import annotations

import ctypes
import os
import time
from typing import Any

import numpy as np

from auv_env.core import plugin as _plugin
from controllers import heading_pd, pid_depth, speed_pi
from controllers.composite import CompositeBatch

_P, _I, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
_NBASE = 33  # the base columns (auv_env.loop.runner.BASE_COLUMNS)
#: the status of a run stopped by a command that is not finite (the others: ``auv_advance_rows``'s)
BAD_COMMAND = 5
#: by role: the batch class the C step reproduces, its command channel and its signals' names in the
#: order its ``signals()`` gives them
_ROLES = {
    "depth": (
        pid_depth.PidDepthBatch, 0,
        ("e_z", "theta_c", "theta_ff", "e_theta", "int_z", "int_theta", "delta_s_unsat"),
    ),
    "heading": (heading_pd.HeadingPdBatch, 1, heading_pd.SIGNALS),
    "speed": (speed_pi.SpeedPiBatch, 2, speed_pi.SIGNALS),
}  # fmt: skip


class _Chunk(ctypes.Structure):
    """``AuvChunk`` of ``src/batch_loop.c``, field for field."""

    _fields_ = [
        ("ms", _P), ("ds", _P), ("mf", _P), ("df", _P),
        ("n", _I), ("nstep", _I), ("control_spec", _I), ("nctrl", _I), ("nstate", _I),
        ("dt", _D), ("phys", _P), ("last_ctrl", _P),
        ("act", _I * 3), ("ud_dout", _I), ("ud_cur", _I * 3),
        ("t_col", _I), ("q_col", _I), ("v_col", _I), ("qacc_adr", _I), ("body", _I),
        ("sens_adr", _I), ("nsens", _I), ("env_adr", _I),
        ("weight", _P), ("buoyancy", _P), ("max_speed", _D), ("max_rate", _D),
        ("table", _P), ("stride", _I), ("applied_col", _I), ("parts_col", _I), ("nparts", _I),
        ("wave_col", _I), ("env_col", _I), ("nenv", _I),
        ("k0", _I), ("m", _I), ("j0", _I), ("nin", _I), ("nlog", _I), ("period", _D),
        ("refs", _P), ("noise", _P), ("has_noise", _P), ("dist_log", _P), ("dist_steps", _P),
        ("log", _P), ("ncol", _I), ("nsig", _I), ("sig_at", _I * 3), ("nhydro", _I), ("has_env", _I),
        ("every", _I * 3), ("pid", _P), ("hdg", _P), ("spd", _P), ("ts_pid", _D), ("ts_spd", _D),
        ("cstate", _P), ("active", _P), ("status", _P), ("stop_k", _P),
    ]  # fmt: skip


def _function() -> Any:
    """The library's ``auv_chunk_rows``, or None (none there, or another layout of its structure)."""
    try:
        lib = ctypes.CDLL(str(_plugin.load_plugin()))
        fn, size = lib.auv_chunk_rows, lib.auv_chunk_size
    except (AttributeError, OSError):
        return None
    size.restype = _I
    if size() != ctypes.sizeof(_Chunk):
        return None
    fn.argtypes = [ctypes.POINTER(_Chunk)]
    fn.restype = _I
    return fn


class NativeLoop:
    """A batch's periods in C (see the module docstring); build it with :meth:`of`."""

    def __init__(self, fn: Any, fields: dict[str, Any], kids: dict[str, Any], every: dict[str, int]):
        self._fn = fn
        #: wall time [s] in ``auv_chunk_rows`` (MuJoCo, the controllers and the log rows together)
        self.loop_s = 0.0
        self._held: list[np.ndarray] = []  # the arrays the structure points into
        c = self._c = _Chunk()
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                arr = np.ascontiguousarray(value)
                if arr is not value:  # the plant's own tables are written in place
                    raise ValueError(f"the plant's {name} is not contiguous")
                self._held.append(arr)
                value = arr.ctypes.data
            elif isinstance(value, list):
                value = (_I * 3)(*(int(v) for v in value))
            setattr(c, name, value)
        n = fields["n"]
        self.n = n
        self.sig_names: list[str] = []
        sig_at = [0, 0, 0]
        for role, kid in kids.items():
            _, channel, names = _ROLES[role]
            sig_at[channel] = len(self.sig_names)
            self.sig_names += [f"{role}.{k}" for k in names]
        c.nsig, c.sig_at = len(self.sig_names), (_I * 3)(*sig_at)
        c.every = (_I * 3)(*(every[r] for r in ("depth", "heading", "speed")))
        settings = {r: self._keep(np.ascontiguousarray(kids[r].native_settings(), dtype=float)) for r in kids}
        c.pid, c.hdg, c.spd = (settings[r].ctypes.data for r in ("depth", "heading", "speed"))
        c.ts_pid, c.ts_spd = kids["depth"].sample_time, kids["speed"].sample_time
        self.cstate = self._keep(np.zeros((n, 19)))
        self.active = self._keep(np.ones(n, dtype=np.uint8))
        self.stop_k = self._keep(np.zeros(n, dtype=np.intc))
        self.status = fields["status"]
        c.cstate, c.active, c.stop_k = (
            self.cstate.ctypes.data,
            self.active.ctypes.data,
            self.stop_k.ctypes.data,
        )

    def _keep(self, a: np.ndarray) -> np.ndarray:
        self._held.append(a)
        return a

    @classmethod
    def of(cls, plant: Any, controller: Any, sensing: Any) -> NativeLoop | None:
        """The C loop of a batch's plant and controller, or None where it does not apply."""
        if os.environ.get("AUV_NATIVE_LOOP", "1") == "0" or sensing is not None:
            return None
        fields = plant.native_fields() if hasattr(plant, "native_fields") else None
        if fields is None or type(controller) is not CompositeBatch:
            return None
        kids = controller._kids
        if set(kids) != set(_ROLES) or any(type(kid) is not _ROLES[r][0] for r, kid in kids.items()):
            return None
        fn = _function()
        if fn is None:
            return None
        return cls(fn, fields, kids, controller._every)

    def log(self, chunk: int, hydro: int, env: bool) -> np.ndarray:
        """A new log of one chunk, ``(run, column, sample)``, that the periods' rows go to.

        Its columns: the base columns, :attr:`sig_names`, ``hydro`` hydrodynamic parts (the parts,
        then the wave force where ``hydro`` holds more than the parts), then the ``env.*`` signals
        (``env``): a run's block of a chunk is ``log[i, :, :rows]``, its columns contiguous.
        """
        c = self._c
        c.nhydro, c.has_env = hydro, int(env)
        if hydro and hydro == c.nparts:
            c.wave_col = -1  # no waves: the parts alone
        c.ncol = _NBASE + c.nsig + hydro + (c.nenv if env else 0)
        c.nlog = chunk
        self._log = np.empty((self.n, c.ncol, chunk))
        c.log = self._log.ctypes.data
        return self._log

    def inputs(
        self,
        refs: np.ndarray,
        noise: np.ndarray,
        has_noise: np.ndarray,
        dist_log: np.ndarray,
        dist_steps: np.ndarray,
    ) -> None:
        """The chunk's inputs (:meth:`auv_env.runs.engine._Batch._inputs`'s arrays)."""
        c = self._c
        arrays = [np.ascontiguousarray(a) for a in (refs, noise, dist_log, dist_steps)]
        flags = np.ascontiguousarray(has_noise, dtype=np.uint8)
        self._inputs = (*arrays, flags)
        c.refs, c.noise, c.dist_log, c.dist_steps = (a.ctypes.data for a in arrays)
        c.has_noise = flags.ctypes.data
        c.nin = refs.shape[1]
        c.nstep = dist_steps.shape[2]

    def run(self, k0: int, j0: int, m: int, period: float, active: np.ndarray) -> list[tuple[int, int]]:
        """Periods ``k0 .. k0 + m - 1`` (samples ``j0 ..`` of the chunk) of the ``active`` runs.

        Returns the runs that stopped, as (run, status): 5 for a command that is not finite, else
        ``auv_advance_rows``'s status of the failed period; ``active`` is updated.
        """
        c = self._c
        self.active[:] = active
        c.k0, c.j0, c.m, c.period = k0, j0, m, period
        self.status[:] = 0
        c0 = time.perf_counter()
        got = self._fn(ctypes.byref(c))
        self.loop_s += time.perf_counter() - c0
        if got != self.n:
            raise RuntimeError("auv_chunk_rows refused its arguments")
        stopped = np.flatnonzero(active & (self.active == 0))
        active[:] = self.active.astype(bool)
        return [(int(i), int(self.status[i])) for i in stopped]
