"""Bad input is refused before anything runs: exit status 2 and one line naming the file, key and value.

Encodings, output folders, scheduler addresses, plugin settings on both plants, physically
impossible coefficients, runs that would not fit in memory, sweeps too large to expand; and a
truncated result file given to ``auv report``.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest
from click.testing import CliRunner

from auv_env import cli
from auv_env.scenario import cost

BASE = """\
name = "bad"
duration = 1.0

[plant]
kind = "{plant}"

[controller]
name = "constant"
"""


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args))


@pytest.fixture()
def scenario(tmp_path):
    def make(plant="reduced3", text=None):
        p = tmp_path / f"{plant}.toml"
        p.write_text(text if text is not None else BASE.format(plant=plant))
        return p

    return make


def refused(res, line):
    assert res.exit_code == 2, res.output
    assert res.output == f"error: {line}\n"
    assert "Traceback" not in res.output


@pytest.mark.parametrize(
    "data, why",
    [
        ('name = "x"\n'.encode("utf-16"), "the file is UTF-16 text; scenario files are UTF-8 (TOML)"),
        (b"\x7fELF\x02\x01\x01\x00\x00\x00", "a binary file (it holds NUL bytes), not a TOML scenario"),
        (
            b'duration = 1.0\nname = "caf\xe9"\n',
            "not UTF-8 text (byte 0xe9 at line 2); scenario files are UTF-8 (TOML)",
        ),
    ],
    ids=["utf16", "binary", "latin1"],
)
def test_encodings(tmp_path, data, why):
    p = tmp_path / "s.toml"
    p.write_bytes(data)
    refused(invoke("run", str(p), "--out", str(tmp_path / "o")), f"{p}: {why}")


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    from auv_env.scenario import load_scenario

    p = tmp_path / "s.toml"
    p.write_bytes(b"\xef\xbb\xbf" + BASE.format(plant="reduced3").encode())
    assert load_scenario(p).name == "bad"


def test_output_folders(scenario, tmp_path):
    (tmp_path / "afile").write_text("x")
    s = str(scenario())
    refused(
        invoke("run", s, "--out", str(tmp_path / "afile")),
        f"--out {tmp_path / 'afile'}: not a folder (a file of that name exists)",
    )
    refused(
        invoke("sweep", s, "--out", str(tmp_path / "afile" / "x")),
        f"--out {tmp_path / 'afile' / 'x'}: cannot create the folder (Not a directory)",
    )


def test_a_read_only_output_folder(scenario, tmp_path):
    """Refused with the OS's reason; as root, the command runs without the capability to override it.

    Root writes into a 0555 folder through CAP_DAC_OVERRIDE, so there the command runs in a child
    that dropped that capability (and CAP_DAC_READ_SEARCH) from its bounding set with ``setpriv``:
    the same uid, the same files readable, and a folder it cannot write into.
    """
    import os
    import shutil
    import subprocess
    import sys

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    args = ["run", str(scenario()), "--out", str(ro)]
    line = f"--out {ro}: cannot write there (Permission denied)"
    try:
        if not os.access(ro, os.W_OK):
            refused(invoke(*args), line)
            return
        setpriv = shutil.which("setpriv")
        assert setpriv is not None, "root runs this test through setpriv (util-linux): not on PATH"
        drop = "-dac_override,-dac_read_search"
        res = subprocess.run(
            [
                setpriv,
                f"--bounding-set={drop}",
                f"--inh-caps={drop}",
                sys.executable,
                "-m",
                "auv_env.cli",
                *args,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert res.returncode == 2, res.stdout + res.stderr
        assert res.stdout + res.stderr == f"error: {line}\n"
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


@pytest.fixture()
def silent_port():
    """A loopback socket that accepts connections and never answers."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []
    stop = threading.Event()

    def accept():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                pass

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield srv.getsockname()[1]
    stop.set()
    t.join()
    for c in held:
        c.close()
    srv.close()


def test_scheduler_addresses(scenario, tmp_path, silent_port):
    s = str(scenario())
    out = str(tmp_path / "o")
    refused(
        invoke("sweep", s, "--out", out, "--scheduler", "nonsense"),
        "--scheduler nonsense: not a scheduler address; expected tcp://host:port",
    )
    refused(
        invoke("sweep", s, "--out", out, "--scheduler", "tcp://127.0.0.1:1"),
        "--scheduler tcp://127.0.0.1:1: cannot connect (Connection refused)",
    )
    t0 = time.monotonic()
    addr = f"tcp://127.0.0.1:{silent_port}"
    refused(
        invoke("sweep", s, "--out", out, "--scheduler", addr),
        f"--scheduler {addr}: no Dask scheduler answered (no answer within 3 s)",
    )
    assert time.monotonic() - t0 < 30  # the connect timeout, not minutes


@pytest.mark.parametrize("plant", ["reduced3", "mujoco6dof"])
@pytest.mark.parametrize(
    "setting, message",
    [
        (
            'plant.overrides.terms="garbage"',
            'plant.overrides.terms = "garbage": expected "all", "none" or names from: '
            "added_mass drag lift fins propulsion hydrostatics",
        ),
        (
            'plant.overrides.r_B="a b c"',
            'plant.overrides.r_B = "a b c": expected three numbers [m], e.g. "0 0 0"',
        ),
        (
            "plant.overrides.thrust_max=-10",
            "plant.overrides.thrust_max = -10.0: must be >= thrust_min = 0 [N]",
        ),
        (
            "plant.overrides.W=-299",
            "plant.overrides.W = -299.0: must be > 0 [N] (the weight; a vehicle has positive mass)",
        ),
        ("plant.overrides.B=-1", "plant.overrides.B = -1.0: must be >= 0 [N] (the buoyancy)"),
        (
            "plant.overrides.g=0",
            "plant.overrides.g = 0.0: must be > 0 [m/s^2] (gravity: the Froude-Krylov mass B / g, "
            "wave dispersion)",
        ),
        (
            "plant.overrides.N_vdot=5",
            "plant.overrides.N_vdot = 5.0: must equal Y_rdot = 1.93 (M_A is symmetric)",
        ),
    ],
    ids=["terms", "r_B", "thrust_max", "W", "B", "g", "symmetry"],
)
def test_plugin_settings_and_impossible_coefficients_on_both_plants(
    scenario, tmp_path, plant, setting, message
):
    res = invoke("run", str(scenario(plant)), "--out", str(tmp_path / "o"), "--set", setting)
    refused(res, f"--set {setting}: {message}")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


@pytest.mark.parametrize("plant", ["reduced3", "mujoco6dof"])
def test_added_mass_that_makes_the_inertia_indefinite(scenario, tmp_path, plant):
    import numpy as np

    from auv_env.core.vehicle import load_vehicle_params
    from auv_env.scenario import plant_checks

    p = load_vehicle_params()
    # the pitch entry of M_RB + M_A is I_yy - M_qdot: positive for the vehicle, negative beyond I_yy
    coef = dict(p.coef, M_qdot=1000.0)
    low = float(np.linalg.eigvalsh(plant_checks.total_inertia(coef))[0])
    assert low < 0 and np.linalg.eigvalsh(plant_checks.total_inertia(p.coef))[0] > 0
    res = invoke(
        "run", str(scenario(plant)), "--out", str(tmp_path / "o"), "--set", "plant.overrides.M_qdot=1000"
    )
    refused(
        res,
        "--set plant.overrides.M_qdot=1000: plant.overrides.M_qdot = 1000.0: the vehicle's inertia "
        f"M_RB + M_A would not be positive definite (smallest eigenvalue {low:.4g}); added-mass "
        "coefficients are negative, or small beside the rigid body's",
    )
    # a plausible change is accepted
    assert (
        invoke(
            "run", str(scenario(plant)), "--out", str(tmp_path / "o"), "--set", "plant.overrides.M_qdot=-6"
        ).exit_code
        == 0
    )


def test_a_run_that_would_not_fit_in_memory(scenario, tmp_path):
    s = scenario("mujoco6dof")
    settings_cols = cost.log_columns({"logging": {"hydro": True}})
    res = invoke(
        "run", str(s), "--out", str(tmp_path), "--set", "duration=1e5", "--set", "limits.memory=4096"
    )
    need = cost.PROCESS_BYTES + 1e7 * settings_cols * cost.BYTES_PER_VALUE
    refused(
        res,
        "--set duration=1e5: duration = 100000.0: the run would need about "
        f"{cost.gib(need)} of memory (10000000 samples of 0.01 s x about {settings_cols} columns, and the "
        "process), more than 4 GiB (limits.memory = 4096 MiB); shorten duration, lengthen the controller's "
        "sample_time, set logging.hydro = false or raise limits.memory",
    )
    # 41 GiB: the process and 36 bytes per logged value, the bound of the measured peak of a one-run
    # process (benchmarks/batch_memory.py --single)
    assert need == pytest.approx(384 * 2**20 + 1e7 * (33 + 48 + 40) * 36)


def test_a_sweep_too_large_is_refused_before_it_is_expanded(tmp_path):
    values = ", ".join(f"{i * 1e-4:.4f}" for i in range(1000))
    text = (
        BASE.format(plant="reduced3")
        + f'[sweep.grid]\n"controller.delta_s" = [{values}]\n"controller.delta_r" = [{values}]\n'
    )
    p = tmp_path / "big.toml"
    p.write_text(text)
    t0 = time.monotonic()
    res = invoke("sweep", str(p), "--out", str(tmp_path / "o"))
    refused(
        res,
        f'{p}: [sweep] has 1000000 runs (1000 values of "controller.delta_s" x 1000 values of '
        '"controller.delta_r"), more than the limit of 100000 (auv sweep --max-runs)',
    )
    assert time.monotonic() - t0 < 20  # computed, not expanded (expanding took about 35 minutes)
    res = invoke("sweep", str(p), "--out", str(tmp_path / "o"), "--max-runs", "999999")
    assert res.exit_code == 2 and "more than the limit of 999999" in res.output


def test_a_timestep_that_cannot_finish_is_warned_about(scenario, tmp_path):
    from auv_env.scenario import load_scenario

    sc = load_scenario(scenario("mujoco6dof"), ("plant.timestep=1e-7", "duration=100"))
    wall = cost.predicted_wall_time(sc.settings)
    assert wall == pytest.approx(1e9 * cost.STEP_COST_S["mujoco6dof"] + 1e4 * cost.PERIOD_COST_S)
    [w] = cost.warnings(sc.settings, "s.toml")
    assert w == (
        "s.toml: plant.timestep = 1e-07 with duration = 100.0: about 9.7 h of wall time predicted per run "
        "(1e+09 physics steps); its time limit is 4.1 days (limits.run_timeout)"
    )
    assert cost.run_timeout(sc.settings) == pytest.approx(60 + 10 * wall)
    assert cost.warnings(load_scenario(scenario("mujoco6dof")).settings, "s.toml") == []


def test_a_truncated_result_given_to_report(tmp_path):
    from auv_env.runs import batch, outputs
    from auv_env.scenario import expand, loads_scenario

    specs = expand(
        loads_scenario(BASE.format(plant="reduced3") + '[sweep.grid]\n"controller.delta_s" = [0.0, 0.01]\n')
    )
    rep = batch.run_many(specs, tmp_path, workers=1, progress=False)
    path = outputs.write_sweep_summary(tmp_path, rep.summaries, ["controller.delta_s"])
    path.write_bytes(path.read_bytes()[:200])
    res = invoke("report", str(tmp_path))
    assert res.exit_code == 2 and res.output.count("\n") == 1
    assert res.output.startswith(f"error: {tmp_path}: unreadable results: ")
    assert "summary.parquet" in res.output
