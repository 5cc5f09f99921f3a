# SPDX-License-Identifier: MIT
"""filtercam.Gantry and the CLI over libusb against the simulator presented as a USB device (umockdev)."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from gantry_support import sim_dir

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier

CHILD = r"""
import json
from filtercam import Gantry, _core
from gantry_support import configure, sim_client_module, sim_dir
import os

fc = sim_client_module()
sim = fc.Client(os.environ["FILTERCAM_SIM_SOCKET"], near=[str(sim_dir())])
out = {"devices": _core.device_list()}
with Gantry.open() as g:
    out["where"] = g.description
    configure(g)
    st = g.home()
    out["homed"] = list(st.homed[:3])
    g.move({0: 80.0, 1: 33.0})
    out["head"] = [sim.axis(0, 0).mm, sim.axis(0, 1).mm]
    g.trigger(width_us=500, count=2, interval_us=5000)
    out["fired"] = [ev.fields["index"] for ev in g.events(timeout=1.0) if ev.name == "TRIGGER_FIRED"]
    sim.inject(0, "unplug")
    out["kinds"] = [next(ev.kind for ev in g.events(timeout=5.0) if ev.kind == "disconnected")]
    sim.inject(0, "replug")
    out["kinds"].append(next(ev.kind for ev in g.events(timeout=10.0) if ev.kind == "reconnected"))
    out["after"] = float(g.status().position_mm[0])
print(json.dumps(out))
"""


# Ctrl-C over libusb: one opener (the mover, `filtercam gantry move`) holds the device; this script watches the
# simulated head through the simulator's own socket, not through USB.
CTRL_C = r"""
import json, os, signal, subprocess, sys, time
from pathlib import Path
from filtercam import Gantry
from gantry_support import configure, sim_client_module, sim_dir

sim = sim_client_module().Client(os.environ["FILTERCAM_SIM_SOCKET"], near=[str(sim_dir())])
with Gantry.open() as g:
    configure(g)
    g.home(timeout=60)
    start = float(g.status().position_mm[0])
mover = subprocess.Popen([str(Path(sys.executable).with_name("filtercam")), "gantry", "--transport", "usb", "move",
                          "-x", "290"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
deadline = time.monotonic() + 60
# cruising, well away from the start
while sim.axis(0, 0).mm - start < 20 and mover.poll() is None and time.monotonic() < deadline:
    time.sleep(0.005)
at = sim.axis(0, 0).mm
mover.send_signal(signal.SIGINT)
out, err = mover.communicate(timeout=60)
rest = sim.axis(0, 0).mm
time.sleep(0.2)
print(json.dumps({"rc": mover.returncode, "err": err, "start": start, "at": at, "rest": rest,
                  "later": sim.axis(0, 0).mm}))
"""


def _umockdev_missing() -> str:
    probe = subprocess.run(["/usr/bin/python3", "-c", "import gi; gi.require_version('UMockdev', '1.0'); "
                            "from gi.repository import UMockdev"], capture_output=True, text=True)
    return "" if probe.returncode == 0 else "umockdev GI bindings missing (python3-gi, gir1.2-umockdev-1.0)"


@pytest.mark.skipif(bool(_umockdev_missing()), reason=_umockdev_missing() or "umockdev present")
def test_gantry_over_libusb() -> None:
    d = sim_dir()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(["/usr/bin/python3", str(d / "umockdev" / "run.py"), "--daemon", str(d / "filtercam-sim"),
                           "--", sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(r["devices"]) == 1 and r["devices"][0]["access"] == 0
    assert r["devices"][0]["product"] == "filtercam gantry controller"
    assert r["where"].startswith("usb ")
    assert r["homed"] == [True, True, True]
    assert r["head"] == pytest.approx([80.0, 33.0], abs=1 / 80)
    assert r["fired"] == [0, 1]
    assert r["kinds"] == ["disconnected", "reconnected"]
    assert r["after"] == pytest.approx(80.0)


@pytest.mark.skipif(bool(_umockdev_missing()), reason=_umockdev_missing() or "umockdev present")
def test_cli_devices_over_libusb() -> None:
    d = sim_dir()
    proc = subprocess.run(["/usr/bin/python3", str(d / "umockdev" / "run.py"), "--daemon", str(d / "filtercam-sim"),
                           "--", sys.executable, "-c", "from filtercam.cli import main; main()", "devices"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.strip().splitlines()[-1]
    serial = line.split()[0]
    assert len(serial) == 24 and "filtercam gantry controller" in line


@pytest.mark.skipif(bool(_umockdev_missing()), reason=_umockdev_missing() or "umockdev present")
def test_ctrl_c_stops_a_move_over_libusb() -> None:
    from test_gantry_stop import BRAKE_MM, LATENCY_MM

    d = sim_dir()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(["/usr/bin/python3", str(d / "umockdev" / "run.py"), "--daemon", str(d / "filtercam-sim"),
                           "--daemon-arg=--realtime", "--", sys.executable, "-c", CTRL_C],
                          capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    err = r["err"]
    assert r["at"] - r["start"] >= 20, f"the move never got going: {err}"
    assert r["rc"] == 130 and "Traceback" not in err, err
    m = re.search(r"Ctrl-C: stopped \(controlled deceleration\) in state IDLE at x = ([-0-9.]+) mm", err)
    assert m, err
    # what the mover reports is where the head is, at rest, within the deceleration distance of where it was
    assert float(m.group(1)) == pytest.approx(r["rest"], abs=1 / 80)
    assert r["later"] == r["rest"]
    assert 0 <= r["rest"] - r["at"] <= BRAKE_MM + LATENCY_MM
