# SPDX-License-Identifier: MIT
"""`filtercam gantry` / `filtercam devices` against the simulator daemon: output, --json, errors and exit codes."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from gantry_support import daemon

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier


def run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from filtercam.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=120, env={**os.environ, **(env or {})})


def test_cli_drives_the_simulator(tmp_path: Path) -> None:
    with daemon(tmp_path) as (sock, sim):
        t = f"--transport=socket:{sock}"
        r = run("gantry", t, "info")
        assert r.returncode == 0, r.stderr
        assert "protocol 1.0" in r.stdout and "SIMULATED" in r.stdout
        r = run("gantry", t, "--json", "status")
        assert r.returncode == 0 and json.loads(r.stdout)["state"] == "UNHOMED"
        # Unconfigured axes: the device's refusal is one line with the protocol's remedy, exit 3.
        r = run("gantry", t, "home")
        assert r.returncode == 3 and r.stderr.count("\n") == 1 and "CONFIGURE_AXIS" in r.stderr
        for a in range(3):
            for key, value in (("steps_per_mm_milli", 80000), ("travel_min_um", 1000), ("travel_max_um", 299000),
                               ("max_velocity_um_s", 50000), ("max_accel_um_s2", 500000),
                               ("home_fast_um_s", 20000), ("home_slow_um_s", 2000), ("home_backoff_um", 2000),
                               ("flags", 8)):
                r = run("gantry", t, "config", "set", f"axis{a}.{key}", str(value))
                assert r.returncode == 0, r.stderr
        assert run("gantry", t, "config", "save").returncode == 0
        r = run("gantry", t, "--json", "config", "get", "axis1.travel_max_um")
        assert json.loads(r.stdout)["value"] == 299000
        r = run("gantry", t, "home")
        assert r.returncode == 0, r.stderr
        assert "state IDLE" in r.stdout
        r = run("gantry", t, "move", "-x", "120", "-y", "40")
        assert r.returncode == 0 and "x = 120.000 mm" in r.stdout
        assert abs(sim.axis(0, 0).mm - 120.0) < 1 / 80
        r = run("gantry", t, "--json", "trigger", "--count", "2", "--interval-us", "10000")
        pulses = json.loads(r.stdout)["pulses"]
        assert [p["index"] for p in pulses] == [0, 1]
        assert pulses[1]["device_us"] - pulses[0]["device_us"] == 10000
        assert run("gantry", t, "stop").returncode == 0
        assert run("gantry", t, "estop").returncode == 0
        r = run("gantry", t, "move", "-x", "10")
        assert r.returncode == 3 and "ESTOP" in r.stderr
        assert run("gantry", t, "clear").returncode == 0
        r = run("gantry", t, "move", "-x", "10")  # positions lost after the e-stop
        assert r.returncode == 3 and "HOME" in r.stderr
        r = run("gantry", t, "move")
        assert r.returncode == 2 and "give at least one" in r.stderr


def test_cli_errors_without_a_device(tmp_path: Path) -> None:
    r = run("gantry", f"--transport=socket:{tmp_path}/none.sock", "status")
    assert r.returncode == 4 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr
    assert "filtercam sim" in r.stderr
    r = run("gantry", "--device", "0123", "status")  # USB, nothing attached here
    assert r.returncode in (4, 5) and "Traceback" not in r.stderr
    r = run("devices", "--json")
    assert r.returncode == 0 and json.loads(r.stdout) == {"controllers": [], "bootloaders": []}


def test_filtercam_sim_starts_the_daemon(tmp_path: Path) -> None:
    sock = str(tmp_path / "cli.sock")
    proc = subprocess.Popen([sys.executable, "-c", "from filtercam.cli import main; main()", "sim", "--socket", sock],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert f"listening on {sock}" in proc.stdout.readline()
        r = run("gantry", f"--transport=socket:{sock}", "--json", "info")
        assert r.returncode == 0, r.stderr
        assert "SIMULATED" in json.loads(r.stdout)["capability_names"]
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_plan_is_checked_against_the_connected_gantry(tmp_path: Path) -> None:
    from gantry_support import configure

    from filtercam.gantry import Gantry

    readme = ["plan", "--sensor", "imx477", "--basis", "bell", "--support", "4", "--spacing", "10", "--distance", "30",
              "--source-size", "100x100", "--source-distance", "200"]
    with daemon(tmp_path) as (sock, _sim):
        with Gantry.open(transport=f"socket:{sock}") as g:
            configure(g)
        env = {"FILTERCAM_TRANSPORT": f"socket:{sock}"}
        r = run(*readme, "--check-gantry", "--out", str(tmp_path / "plan.toml"), env=env)
        assert r.returncode == 2 and "but axis 0 travels only 1 … 299 mm (298 mm)" in r.stderr, r.stderr
        assert not (tmp_path / "plan.toml").exists()
        small = [{"100x100": "20x20", "200": "20"}.get(a, a) for a in readme]  # a small source close to S
        r = run(*small, "--check-gantry", "--origin-mm", "150,150", env=env)
        assert r.returncode == 0, r.stderr
        r = run(*small, "--check-gantry", "--origin-mm", "0,0", env=env)
        assert r.returncode == 2 and "outside axis 0's travel" in r.stderr and "move the origin to" in r.stderr
