# SPDX-License-Identifier: MIT
"""20 seeded interruptions of a scan — SIGKILL of the host process at random moments, and Ctrl-C — each followed
by `filtercam scan --resume`, a controller unplugged and power-cycled mid-scan (the in-process simulator), and the
simulated camera unplugged mid-scan (`filtercam scan` itself):
every resumed data set is bit-identical (file contents) to the uninterrupted one,
no position is lost and none is measured twice (the journal lists each exactly once)."""
from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from scan_support import CLI, cli, dataset_bytes, plan_text

from filtercam.errors import DisconnectedError, FiltercamError
from filtercam.scan import dataset
from filtercam.scan.journal import Journal
from filtercam.scan.plan import parse
from filtercam.scan.sequencer import Progress, Sequencer

SCANS = 5          # data sets
KILLS_PER_SCAN = 4  # interruptions of each: 5 x 4 = 20


def _records(folder: Path) -> list[dict[str, object]]:
    with Journal(folder / dataset.JOURNAL) as j:
        return j.records()


def _interrupt(cmd: list[str], delay: float, sig: int) -> int:
    """Run the CLI, send `sig` after `delay` seconds (if still running); its exit code."""
    p = subprocess.Popen([*CLI, *cmd], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        p.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        p.send_signal(sig)
    p.wait(timeout=120)
    return p.returncode


def test_twenty_interruptions_resume_bit_identical(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text())
    ref = tmp_path / "ref"
    assert cli("scan", plan, "--out", ref).returncode == 0
    want = dataset_bytes(ref)
    # how long one uncut run takes here, so that the interruptions land anywhere in it (start-up included)
    t0 = time.monotonic()
    assert cli("scan", plan, "--out", tmp_path / "timing").returncode == 0
    span = time.monotonic() - t0
    rng = random.Random(12)
    interruptions = 0
    for k in range(SCANS):
        data = tmp_path / f"scan{k}"
        started = False
        for _ in range(KILLS_PER_SCAN):
            sig = signal.SIGINT if rng.random() < 0.25 else signal.SIGKILL
            cmd = ["scan", "--resume", str(data)] if started else ["scan", str(plan), "--out", str(data)]
            _interrupt(cmd, rng.uniform(0.05, span), sig)
            interruptions += 1
            started = started or (data / dataset.MANIFEST).exists()
        out = cli(*(["scan", "--resume", data] if started else ["scan", plan, "--out", data]))
        assert out.returncode == 0, out.stderr
        assert dataset_bytes(data) == want, f"scan {k} differs from the uninterrupted one"
        positions = [r["key"] for r in _records(data) if r["event"] == "position"]
        manifest = json.loads((data / "manifest.json").read_text())
        assert sorted(positions) == sorted(p["key"] for p in manifest["positions"])  # none lost
        assert len(positions) == len(set(positions))  # none measured (journaled) twice
        assert dataset.check(data).complete
    assert interruptions == 20


def test_unplugged_and_power_cycled_controller_resume_bit_identical(tmp_path: Path) -> None:
    """The in-process simulator's USB cable pulled mid-scan, then (in the resumed run) its power cut mid-scan: each
    stops the run with an error, and a resume completes a data set equal to an uninterrupted one. (The simulated
    camera follows only an in-process simulator, so the daemon is not used here.)"""
    text = plan_text()
    Sequencer(parse(text), tmp_path / "ref").run()
    want = dataset_bytes(tmp_path / "ref")
    data = tmp_path / "data"
    seq: Sequencer

    def inject_at(done: int, spec: str) -> Callable[[Progress], None]:
        def on_progress(p: Progress) -> None:
            if p.done == done:
                assert seq.gantry is not None
                seq.gantry.sim_inject(spec)
        return on_progress

    seq = Sequencer(parse(text), data, progress=inject_at(4, "unplug"))
    with pytest.raises(FiltercamError):
        seq.run()
    assert 3 <= dataset.check(data).positions_done < 18  # consistent and partial
    seq = Sequencer.resume(data, progress=inject_at(5, "power-loss"))
    with pytest.raises(FiltercamError):
        seq.run()
    assert 7 <= dataset.check(data).positions_done < 18
    Sequencer.resume(data).run()
    assert dataset_bytes(data) == want
    positions = [r["key"] for r in _records(data) if r["event"] == "position"]
    assert len(positions) == len(set(positions)) == 18


# `filtercam scan` with the simulated camera unplugged after UNPLUG_AFTER frames (the C camera's injected fault,
# fc_camera_sim_unplug_after: every later dequeue fails with FC_ERR_DISCONNECTED, as V4L2 does on ENODEV)
UNPLUG_AFTER = 7
UNPLUGGING_CLI = f"""
from filtercam.scan import sequencer
scan = sequencer.Sequencer._scan
def unplugging(self, g, cam, camera, calibration, journal):
    camera._h.sim_unplug_after({UNPLUG_AFTER})
    return scan(self, g, cam, camera, calibration, journal)
sequencer.Sequencer._scan = unplugging
from filtercam.cli import main
main()
"""


def test_camera_unplugged_mid_scan_stops_cleanly_and_resumes_bit_identical(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text())
    ref = tmp_path / "ref"
    assert cli("scan", plan, "--out", ref).returncode == 0
    data = tmp_path / "data set"  # a space: the resume command printed must be exact, quoted
    out = subprocess.run([sys.executable, "-c", UNPLUGGING_CLI, "scan", str(plan), "--out", str(data)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == DisconnectedError.exit_code, out.stderr
    assert "camera: " in out.stderr and "the camera is gone" in out.stderr and "Traceback" not in out.stderr
    assert f"Resume with: filtercam scan --resume '{data}'" in out.stderr
    state = dataset.check(data)
    assert state.positions_done == UNPLUG_AFTER  # the positions whose frames came, every one complete
    assert not state.complete
    resumed = cli("scan", "--resume", data)  # the camera back: a new run opens it again
    assert resumed.returncode == 0, resumed.stderr
    assert dataset_bytes(data) == dataset_bytes(ref)
    positions = [r["key"] for r in _records(data) if r["event"] == "position"]
    assert len(positions) == len(set(positions)) == 18
