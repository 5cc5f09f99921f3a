# SPDX-License-Identifier: MIT
"""Scans triggered by the host's GPIO line (docs/scans.md, "Host GPIO trigger"): the plan keys and their errors,
`plan --check`, and `filtercam scan` against the umockdev fake chips of sim/umockdev/run_gpio.py, where the
simulated camera follows SIMCAM_TRIGGER (wired to the host's CAM_TRIGGER) and the strobe CAM_STROBE follows it too."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from scan_support import CLI, cli, plan_text

from filtercam import exr
from filtercam.errors import InputError
from filtercam.scan import dataset
from filtercam.scan.journal import Journal
from filtercam.scan.plan import check_lines, parse

ROOT = Path(__file__).resolve().parents[2]
RUN_GPIO = ROOT / "sim" / "umockdev" / "run_gpio.py"
TRIGGER = 'trigger = "gpio"'
LINE = 'gpio_trigger = { chip = "gpiochip0", line = "CAM_TRIGGER" }'
STROBE = 'gpio_strobe = { chip = "fake-soc", line = "CAM_STROBE" }'
SIM_INPUT = 'sim_trigger_input = { chip = "gpiochip1", line = "SIMCAM_TRIGGER" }'


def gpio_plan(*lines: str) -> str:
    return plan_text(extra="\n".join(lines))


@pytest.mark.parametrize("lines, message", [
    ((TRIGGER, SIM_INPUT), "scan.trigger = 'gpio' needs scan.gpio_trigger"),
    ((TRIGGER, LINE), "the simulated camera needs scan.sim_trigger_input"),
    ((LINE,), "scan.gpio_trigger is for the host GPIO trigger; set scan.trigger = 'gpio'"),
    (('trigger = "host"',), "scan.trigger must be one of 'controller', 'gpio', got 'host'"),
    ((TRIGGER, 'gpio_trigger = "gpiochip0:CAM_TRIGGER"', SIM_INPUT), "scan.gpio_trigger must be a table"),
    ((TRIGGER, 'gpio_trigger = { chip = "gpiochip0", line = "" }', SIM_INPUT),
     "scan.gpio_trigger: chip and line must be non-empty strings"),
    ((TRIGGER, LINE, 'gpio_strobe = { chip = "x", line = "y", pull = "up" }', SIM_INPUT),
     "scan.gpio_strobe must be a table"),
    ((TRIGGER, LINE, SIM_INPUT, 'camera = "v4l2:/dev/video9"', 'camera_calibration = "cal.exr"'),
     "scan.sim_trigger_input is the simulated camera's input; a real camera is wired to scan.gpio_trigger"),
])
def test_bad_trigger_keys_are_refused_naming_the_key(lines: tuple[str, ...], message: str) -> None:
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse(gpio_plan(*lines))


def test_plan_check_shows_the_trigger_source(tmp_path: Path) -> None:
    assert any("the controller's trigger output" in line for line in check_lines(parse(plan_text())))
    plan = tmp_path / "plan.toml"
    plan.write_text(gpio_plan(TRIGGER, LINE, STROBE, SIM_INPUT))
    out = cli("plan", "--check", plan)
    assert out.returncode == 0, out.stderr
    assert ("trigger       host GPIO line CAM_TRIGGER on gpiochip0, pulsed after each settled move; frames matched "
            "by the strobe edges of CAM_STROBE on fake-soc; the simulated camera follows SIMCAM_TRIGGER on "
            "gpiochip1") in out.stdout


def under_fake_chips(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """The CLI with the fake GPIO chips as /dev/gpiochip0 and 1; skips where umockdev is missing."""
    out = subprocess.run(["/usr/bin/python3", str(RUN_GPIO), "--", *CLI, *map(str, args)], capture_output=True,
                         text=True, timeout=600)
    if out.returncode == 77:
        pytest.skip(out.stderr.strip())
    return out


@pytest.mark.parametrize("strobe", [False, True])
def test_scan_fired_by_the_host_gpio_line(tmp_path: Path, strobe: bool) -> None:
    """Every position measured with pulses the host fired on CAM_TRIGGER, as the simulated camera saw them on its
    input: the same images, bit for bit, as the controller-triggered scan of the same plan (the simulated sensor's
    noise is keyed by position, film and exposure, so only the trigger path differs)."""
    text = gpio_plan(TRIGGER, LINE, *([STROBE] if strobe else []), SIM_INPUT)
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    data = tmp_path / "gpio"
    out = under_fake_chips("scan", plan, "--out", data)
    assert out.returncode == 0, out.stderr
    rep = dataset.check(data)
    assert rep.complete and not rep.problems and rep.positions_done == 18
    manifest = dataset.read_manifest(data)
    assert manifest["camera"]["trigger_source"] == {
        "kind": "gpio", "line": {"chip": "gpiochip0", "line": "CAM_TRIGGER", "active_low": False},
        "strobe": {"chip": "fake-soc", "line": "CAM_STROBE", "active_low": False} if strobe else None,
        "matched_by": "strobe edges" if strobe else "host pulse times"}
    with Journal(data / dataset.JOURNAL) as journal:
        positions = [r for r in journal.records() if r["event"] == "position"]
    assert len(positions) == 18
    for r in positions:
        assert r["trigger_device_us"] == [0] and len(r["trigger_host_ns"]) == 1 and r["trigger_host_ns"][0] > 0
    stamps = [r["trigger_host_ns"][0] for r in positions]
    assert stamps == sorted(stamps)  # one pulse per position, fired in plan order

    reference = tmp_path / "controller"
    plain = tmp_path / "plain.toml"
    plain.write_text(plan_text())
    assert cli("scan", plain, "--out", reference).returncode == 0
    for pos in manifest["positions"]:
        got = exr.read(data / pos["file"], dataset.CHANNELS)
        want = exr.read(reference / pos["file"], dataset.CHANNELS)
        for a, b in zip(got, want):
            assert np.array_equal(a, b, equal_nan=True), pos["key"]


def test_a_missing_trigger_line_is_refused_before_the_data_set_begins(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text(gpio_plan(TRIGGER, 'gpio_trigger = { chip = "gpiochip0", line = "NO_SUCH_LINE" }', SIM_INPUT))
    data = tmp_path / "scan"
    out = under_fake_chips("scan", plan, "--out", data)
    assert out.returncode != 0
    assert 'no line named "NO_SUCH_LINE"' in out.stderr and "Traceback" not in out.stderr
    assert not (data / dataset.MANIFEST).exists()
