"""The fault campaign: faults injected into sweeps and bad inputs given to the CLI, counted.

A fault is *survived with nothing lost* when the sweep ends by itself (or, for a signal, stops
within seconds with no worker left and finishes when started again) and its final
``summary.parquet`` equals a clean sweep's, except for the row of a run that is itself at fault,
which must be recorded as failed with the expected reason. A bad input is *refused cleanly* when
the command exits with status 2 printing one line that starts with ``error:`` (no traceback).

Run from the repository root (it uses the ``faulty`` test controller of ``tests/faults/``)::

    python benchmarks/fault_campaign.py [--keep DIR]

It prints one line per case and the counts of the benchmarks page (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
FAULTS = ROOT / "tests" / "faults"
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(FAULTS)]

import numpy as np  # noqa: E402
from fault_fixtures import Plan, grid_scenario  # noqa: E402

from auv_env.runs import batch, outputs  # noqa: E402
from auv_env.scenario import expand, loads_scenario  # noqa: E402

VALUES = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
CULPRIT = 0.02
TIMINGS = ("wall_time_s", "real_time_factor")


def specs():
    return expand(loads_scenario(grid_scenario("g", VALUES), "g.toml"))


def table(out):
    cols = outputs.read_sweep_summary(out)
    return {k: v for k, v in cols.items() if k not in TIMINGS}


def rows_equal(a, b, skip=()):
    ka = [i for i, r in enumerate(a["run_id"]) if r not in skip]
    kb = [i for i, r in enumerate(b["run_id"]) if r not in skip]
    if list(a) != list(b) or len(ka) != len(kb):
        return False
    for k in a:
        x, y = a[k][ka], b[k][kb]
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else list(x) == list(y)
        if not same:
            return False
    return True


def culprit_id():
    return next(s.run_id for s in specs() if s.swept["controller.delta_s"] == CULPRIT)


class _Campaign:
    def __init__(self, work: pathlib.Path):
        self.work = work
        self.plan = Plan(work)
        os.environ["AUV_FAULT_PLAN"] = str(self.plan.path)
        os.environ["PYTHONPATH"] = os.pathsep.join([str(FAULTS), str(ROOT), os.environ.get("PYTHONPATH", "")])
        self.n = 0
        self.faults = [0, 0]
        self.inputs = [0, 0]
        self.clean = self.sweep("clean", {})
        assert self.clean is not None

    def folder(self, name):
        self.n += 1
        d = self.work / f"{self.n:02d}-{name}"
        shutil.rmtree(d, ignore_errors=True)
        return d

    def sweep(self, name, plan, out=None, **kw):
        self.plan.set(plan)
        out = out or self.folder(name)
        kw.setdefault("workers", 2)
        rep = batch.run_many(specs(), out, progress=False, **kw)
        outputs.write_sweep_summary(out, rep.summaries, ["controller.delta_s"])
        return out

    def fault(self, name, fn):
        self.faults[0] += 1
        t0 = time.monotonic()
        try:
            ok, detail = fn()
        except Exception as e:  # noqa: BLE001 (a case that breaks counts as not survived)
            ok, detail = False, f"{type(e).__name__}: {e}"
        self.faults[1] += bool(ok)
        print(
            f"{'survived' if ok else 'LOST    '}  {name:<52} {time.monotonic() - t0:5.1f} s  {detail}",
            flush=True,
        )

    def expect(self, out, culprit_error=None, tries=None):
        """Equal to the clean sweep, but for the culprit's row (failed, with that error)."""
        t = table(out)
        skip = {culprit_id()} if culprit_error else set()
        if not rows_equal(t, table(self.clean), skip):
            return False, "summary.parquet differs from the clean sweep's"
        if culprit_error:
            i = list(t["run_id"]).index(culprit_id())
            if t["status"][i] != "failed" or culprit_error not in str(t["error"][i]):
                return False, f"culprit recorded as {t['status'][i]}: {t['error'][i]}"
        if tries is not None and self.plan.tries(CULPRIT) != tries:
            return False, f"{self.plan.tries(CULPRIT)} tries, expected {tries}"
        if list(out.glob("**/*.tmp")):
            return False, "temporaries left"
        return True, "equal to the clean sweep" + (f"; culprit: {culprit_error}" if culprit_error else "")

    # -- faults in runs --------------------------------------------------------------------

    def in_run(self, fault, times, engine=("pool", 1), error=None, tries=None, workers=2, timeout=None):
        def case():
            plan = {CULPRIT: {"fault": fault, "at": 0.3, "times": times}}
            out = self.sweep(
                fault, plan, engine=engine[0], batch_size=engine[1], workers=workers, run_timeout=timeout
            )
            return self.expect(out, error, tries)

        label = (
            f"{fault} x{'always' if times < 0 else times}, {engine[0]} batch {engine[1]}, {workers} workers"
        )
        self.fault(label, case)

    # -- signals ---------------------------------------------------------------------------

    def cli_sweep(self, out, *extra):
        scenario = self.work / "g.toml"
        scenario.write_text(grid_scenario("g", VALUES))
        cmd = [
            sys.executable,
            "-m",
            "auv_env.cli",
            "sweep",
            str(scenario),
            "--out",
            str(out),
            "--no-progress",
        ]
        return [*cmd, *extra]

    def signal_case(self, sig, group=False):
        def case():
            out = self.folder(f"signal-{sig}")
            self.plan.set({CULPRIT: {"fault": "hang", "at": 0.3}})
            cmd = self.cli_sweep(out, "--workers", "2")
            proc = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                start_new_session=True,
                cwd=ROOT,
            )
            deadline = time.monotonic() + 60
            while self.plan.tries(CULPRIT) == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)
            kids = children(proc.pid)
            t0 = time.monotonic()
            (os.killpg if group else os.kill)(proc.pid, sig)
            try:
                proc.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                return False, "did not stop within 20 s"
            stop = time.monotonic() - t0
            deadline = time.monotonic() + 10
            while any(alive(k) for k in kids) and time.monotonic() < deadline:
                time.sleep(0.05)
            if any(alive(k) for k in kids):
                return False, "orphaned workers"
            if sig != signal.SIGKILL and proc.returncode != 128 + sig:
                return False, f"exit status {proc.returncode}"
            self.plan.set({})
            res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
            if res.returncode != 0:
                return False, f"resume exited {res.returncode}"
            ok, detail = self.expect(out)
            return ok, f"stopped in {stop:.1f} s, workers gone, resumed: {detail}"

        name = signal.Signals(sig).name
        self.fault(f"{name} to the main process{' group' if group else ''} mid-sweep", case)

    # -- damaged results -------------------------------------------------------------------

    def damage_case(self, how):
        def case():
            out = self.sweep("damage", {})
            rid = specs()[2].run_id
            ts = out / rid / "timeseries.parquet"
            if how == "truncated":
                ts.write_bytes(ts.read_bytes()[:-100])
            elif how == "deleted":
                ts.unlink()
            else:
                data = bytearray(ts.read_bytes())
                data[len(data) // 2] ^= 0xFF
                ts.write_bytes(bytes(data))
            rep = batch.run_many(specs(), out, workers=2, progress=False)
            outputs.write_sweep_summary(out, rep.summaries, ["controller.delta_s"])
            if rep.damaged != [rid]:
                return False, f"damaged: {rep.damaged}"
            return self.expect(out)

        self.fault(f"a complete run's time series {how}, then restart", case)

    def replace_case(self):
        def case():
            out = self.sweep("replace", {})
            rid = culprit_id()
            before = {p.name: p.read_bytes() for p in (out / rid).iterdir()}
            self.plan.set({CULPRIT: {"fault": "hang", "at": 0.3}})
            text = grid_scenario("g", VALUES).split("[sweep.grid]")[0]
            sc = self.work / "one.toml"
            sc.write_text(text)
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "auv_env.cli",
                    "run",
                    str(sc),
                    "--out",
                    str(out),
                    "--set",
                    f"controller.delta_s={CULPRIT}",
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                start_new_session=True,
                cwd=ROOT,
            )
            deadline = time.monotonic() + 60
            while self.plan.tries(CULPRIT) == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            after = {p.name: p.read_bytes() for p in (out / rid).iterdir()}
            if after != before:
                return False, "the old run folder changed"
            return True, "auv run killed while re-running a complete run: the old folder is intact"

        self.fault("auv run killed while replacing a complete run", case)

    def lock_case(self):
        def case():
            out = self.folder("lock")
            out.mkdir()
            holder = subprocess.Popen(
                [
                    sys.executable,
                    "-c",
                    "import sys,time; from auv_env.runs import outputs\n"
                    "with outputs.sweep_lock(sys.argv[1]):\n print('held', flush=True); time.sleep(60)",
                    str(out),
                ],
                stdout=subprocess.PIPE,
                text=True,
                cwd=ROOT,
            )
            try:
                holder.stdout.readline()
                res = subprocess.run(self.cli_sweep(out), capture_output=True, text=True, cwd=ROOT)
            finally:
                holder.kill()
                holder.wait()
            ok = res.returncode == 2 and f"pid {holder.pid}" in res.stderr
            return ok, res.stderr.strip().splitlines()[-1] if res.stderr else ""

        self.fault("a second sweep into the same --out", case)

    def dask_case(self, fault, times, error=None):
        def case():
            from dask.distributed import LocalCluster

            plan = {CULPRIT: {"fault": fault, "at": 0.3, "times": times}}
            with LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=50,
            ) as c:
                out = self.sweep(f"dask-{fault}", plan, scheduler=c.scheduler_address, run_timeout=5.0)
            return self.expect(out, error)

        self.fault(f"Dask (loopback): {fault} x{'always' if times < 0 else times}", case)

    def scheduler_lost_case(self):
        def case():
            from dask.distributed import LocalCluster

            out = self.folder("scheduler-lost")
            self.plan.set({0.04: {"fault": "hang", "at": 0.3}})
            c = LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=50,
            )
            threading.Timer(4.0, c.close).start()
            try:
                batch.run_many(specs(), out, scheduler=c.scheduler_address, progress=False, run_timeout=60)
            except batch.SchedulerLost as e:
                failed = [
                    s
                    for s in (outputs.read_summary(d) for d in out.iterdir() if d.is_dir())
                    if s and s["status"] != "ok"
                ]
                if failed:
                    return False, f"{len(failed)} runs recorded as failed"
                self.plan.set({})
                out2 = self.sweep("scheduler-lost", {}, out=out)
                ok, detail = self.expect(out2)
                return ok, f"SchedulerLost ({str(e)[:40]}...), nothing recorded as failed; resumed: {detail}"
            return False, "the sweep did not notice"

        self.fault("the Dask scheduler lost mid-sweep", case)

    # -- bad inputs ------------------------------------------------------------------------

    def bad(self, label, args, files=None):
        self.inputs[0] += 1
        for name, data in (files or {}).items():
            p = self.work / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        res = subprocess.run(
            [sys.executable, "-m", "auv_env.cli", *args],
            capture_output=True,
            text=True,
            cwd=self.work,
            timeout=120,
        )
        err = res.stderr.strip()
        ok = (
            res.returncode == 2
            and err.count("\n") == 0
            and err.startswith("error:")
            and "Traceback" not in err
        )
        self.inputs[1] += ok
        last = err.splitlines()[-1][:110] if err else ""
        print(f"{'refused ' if ok else 'UNCLEAR '}  {label:<52} exit {res.returncode}  {last}", flush=True)


def children(pid):
    kids = []
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            f = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(f[1]) == pid and f[0] != "Z":
            kids.append(int(stat.parent.name))
    return kids


def alive(pid):
    try:
        return pathlib.Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def bad_inputs(c: _Campaign):
    base = 'name = "bad"\nduration = 1.0\n[plant]\nkind = "{p}"\n[controller]\nname = "constant"\n'
    files = {f"{p}.toml": base.format(p=p).encode() for p in ("reduced3", "mujoco6dof")}
    for name, data in files.items():
        (c.work / name).write_bytes(data)
    c.bad("UTF-16 scenario", ["run", "u16.toml"], {"u16.toml": base.format(p="reduced3").encode("utf-16")})
    c.bad("binary scenario", ["run", "bin.toml"], {"bin.toml": bytes(range(256))})
    c.bad("Latin-1 scenario", ["run", "l1.toml"], {"l1.toml": b'description = "caf\xe9"\n'})
    c.bad("scenario is a folder", ["run", "."])
    (c.work / "afile").write_text("x")
    c.bad("--out is a file", ["run", "reduced3.toml", "--out", "afile"])
    c.bad("--out below a file", ["sweep", "reduced3.toml", "--out", "afile/x"])
    c.bad("--scheduler malformed", ["sweep", "reduced3.toml", "--scheduler", "nonsense"])
    c.bad("--scheduler refused", ["sweep", "reduced3.toml", "--scheduler", "tcp://127.0.0.1:1"])
    c.bad(
        "--scheduler unresolvable",
        ["sweep", "reduced3.toml", "--scheduler", "tcp://no-such-host.invalid:8786"],
    )
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    c.bad(
        "--scheduler accepts, never answers",
        ["sweep", "reduced3.toml", "--scheduler", f"tcp://127.0.0.1:{srv.getsockname()[1]}"],
    )
    srv.close()
    for plant in ("reduced3", "mujoco6dof"):
        for s in (
            'plant.overrides.terms="garbage"',
            'plant.overrides.r_B="a b c"',
            "plant.overrides.thrust_max=-10",
            "plant.overrides.W=-299",
            "plant.overrides.B=-5",
            "plant.overrides.M_qdot=1000",
            "plant.overrides.Z_wdot=100",
            "plant.overrides.N_vdot=5",
            "plant.overrides.X_prop=0",
            "plant.overrides.M_qabsq=nan",
        ):
            c.bad(f"{plant}: {s}", ["run", f"{plant}.toml", "--set", s])
    c.bad("duration=1e5 (6-DOF: 18 GiB of log)", ["run", "mujoco6dof.toml", "--set", "duration=1e5"])
    c.bad("duration=1e6 (6-DOF)", ["run", "mujoco6dof.toml", "--set", "duration=1e6"])
    values = ", ".join(f"{i * 1e-4:.4f}" for i in range(1000))
    big = (
        base.format(p="reduced3")
        + f'[sweep.grid]\n"controller.delta_s" = [{values}]\n"controller.delta_r" = [{values}]\n'
    )
    c.bad("a sweep of 10^6 runs", ["sweep", "big.toml"], {"big.toml": big.encode()})
    c.bad(
        'name = ".."',
        ["sweep", "dots.toml"],
        {"dots.toml": base.format(p="reduced3").replace('"bad"', '".."').encode()},
    )
    c.bad("--run-timeout=0", ["sweep", "reduced3.toml", "--run-timeout", "0"])
    c.bad("limits.run_timeout=-1", ["run", "reduced3.toml", "--set", "limits.run_timeout=-1"])
    (c.work / "rep").mkdir(exist_ok=True)
    (c.work / "rep" / "summary.parquet").write_bytes(b"PAR1 truncated")
    (c.work / "rep" / "r-1").mkdir(exist_ok=True)
    (c.work / "rep" / "r-1" / "summary.json").write_text(json.dumps({"run_id": "r-1", "status": "ok"}))
    c.bad("truncated summary.parquet to auv report", ["report", "rep"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--keep", type=pathlib.Path, default=None, help="work folder to keep (default: a temporary one)"
    )
    ap.add_argument("--skip-dask", action="store_true", help="leave out the Dask cases")
    args = ap.parse_args()
    work = args.keep or pathlib.Path(tempfile.mkdtemp(prefix="fault-campaign-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    c = _Campaign(work)
    error_died = "worker died: this run killed its worker process each of the 3 times"
    timeout = "timeout: the run exceeded its wall-clock limit of 2 s"
    for fault in ("kill", "crash"):
        c.in_run(fault, 1, tries=2)
        c.in_run(fault, 1, engine=("pool", 3))
        c.in_run(fault, 1, workers=1)
        c.in_run(fault, -1, error=error_died)
        c.in_run(fault, -1, engine=("pool", 3), error=error_died)
    for fault in ("hang", "spin", "hang_hard"):
        c.in_run(fault, -1, error=timeout, timeout=2.0)
        c.in_run(fault, -1, engine=("pool", 3), error=timeout, timeout=2.0, workers=1)
    c.in_run("raise", -1, error="ValueError: injected fault")
    c.in_run("overflow", -1, error="OverflowError: math range error")
    for sig in (signal.SIGTERM, signal.SIGINT):
        c.signal_case(sig)
    c.signal_case(signal.SIGKILL)
    c.signal_case(signal.SIGKILL, group=True)
    for how in ("truncated", "deleted", "corrupted"):
        c.damage_case(how)
    c.replace_case()
    c.lock_case()
    if not args.skip_dask:
        c.dask_case("kill", 1)
        c.dask_case("hang", -1, error="timeout: the run exceeded its wall-clock limit of 5 s")
        c.scheduler_lost_case()
    bad_inputs(c)
    print()
    print(f"faults injected: {c.faults[0]}, survived with nothing lost: {c.faults[1]}")
    print(f"bad inputs tried: {c.inputs[0]}, refused cleanly (exit 2, one line): {c.inputs[1]}")
    print(f"({time.monotonic() - t0:.0f} s; work folder {work})")
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
