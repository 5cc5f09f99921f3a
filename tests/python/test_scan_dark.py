# SPDX-License-Identifier: MIT
"""calibration = ["dark"] steps (docs/scans.md, "Dark frames"): dark frames at the plan's exposure with the light
source off, averaged into a dark map with its variance, used by the merge, recorded in the manifest and journaled
so that a resume does not take them again. The simulated sensor has a dark current (∝ exposure) that the map must
remove: the merged irradiance of a dark scene is consistent with zero within its propagated variance."""
from __future__ import annotations

import itertools
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scan_support import CLI, dataset_bytes, plan_text

from filtercam import exr
from filtercam.camera import Camera
from filtercam.scan import dataset
from filtercam.scan.journal import Journal
from filtercam.scan.plan import parse
from filtercam.scan.sequencer import Progress, ScanAborted, Sequencer
from filtercam.scan.simulated import SimulatedCamera

DARK_E_S = 2e6  # e⁻/s: 2000 e⁻ in the plans' 1 ms exposure (σ 45 e⁻, 1 DN per e⁻), against 5 e⁻ read noise
DARK = f'calibration = ["dark"]\ndark_current_e_s = {DARK_E_S:g}'


def _records(folder: Path, event: str) -> list[dict[str, object]]:
    with Journal(folder / dataset.JOURNAL) as j:
        return [r for r in j.records() if r["event"] == event]


def test_a_dark_scene_merges_to_zero_within_its_variance(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every frame of the scan dark too (the scene's render hook replaced by the dark one): with the dark map
    subtracted the normalised residuals E/σ over every pixel of every file have mean 0 ± 0.02 and variance 1 ± 0.1;
    the map holds the dark current (2000 DN above the sensor's black level). 96 x 72 px x 18 files: the mean's
    standard error is 0.004, half of it the map's error, which every file shares. The light's relay (aux
    output 1) is on while the positions are measured."""
    def dark_scene(self: SimulatedCamera, origin: object, epw: object) -> object:
        """No light at any position; the noise of frame k is the sensor's for index 2^40 + k, none of the dark
        frames' (a frame equal to one of the map's would hide the map's error)."""
        frames = itertools.count(1 << 40)
        nothing = np.zeros((self.sensor.height, self.sensor.width))
        return lambda x_mm, y_mm, exposure_us: (nothing, next(frames))

    monkeypatch.setattr(SimulatedCamera, "render_hook", dark_scene)
    data = tmp_path / "dark"
    outputs: list[int] = []
    seq: Sequencer

    def on_progress(p: Progress) -> None:
        assert seq.gantry is not None
        outputs.append(seq.gantry.get_aux()["outputs"])

    seq = Sequencer(parse(plan_text(width=96, height=72, pitch=150 * 8 / 96,
                                    extra=f'{DARK}\nlight_off = "aux"\nlight_output = 1')), data,
                    progress=on_progress)
    seq.run()
    assert outputs and all(o & 2 for o in outputs)
    z = []
    for rec in _records(data, "position"):
        e, var = exr.read(data / str(rec["file"]), dataset.CHANNELS)
        z.append((e / np.sqrt(var)).ravel())
    zz = np.concatenate(z)
    print(f"dark scene: E/sigma over {zz.size} px: mean {zz.mean():+.4f}, variance {zz.var():.4f}")
    assert abs(zz.mean()) < 0.02 and abs(zz.var() - 1.0) < 0.1, (zz.mean(), zz.var())
    mean, _ = exr.read(data / dataset.DARK_MAP, [("mean", "float"), ("var", "float")])
    assert seq.camera is not None
    with Camera.open(seq.camera.sensor_uri) as camera:  # the sensor's true black level (its model's)
        black = float(np.median(camera._h.sim_calibration().black))
    assert abs(float(np.median(mean)) - black - DARK_E_S * 1e-3) < 2.0


def test_dark_frames_are_journaled_once_and_a_resume_is_bit_identical(tmp_path: Path) -> None:
    """light_off = "prompt": the operator is asked to switch the light off, then on, before the first position;
    the map is in the manifest and the journal once; an abort after 5 positions and the resume take no new dark
    frames (no prompt, one journal record, the same map) and give the uninterrupted scan's files bit for bit."""
    text = plan_text(extra=f'{DARK}\nlight_off = "prompt"')
    ref = tmp_path / "ref"
    asked: list[str] = []
    Sequencer(parse(text), ref, operator=asked.append).run()
    assert [a.split(" ")[4] for a in asked] == ["off", "on"]
    manifest = json.loads((ref / dataset.MANIFEST).read_text())
    assert manifest["calibration"]["steps"] == ["dark"]
    assert manifest["calibration"]["dark"]["file"] == dataset.DARK_MAP
    files = [exr.header(ref / str(r["file"])).attr("filtercam:calibration", "string")
             for r in _records(ref, "position")]
    assert len(set(files)) == 1 and files[0] != manifest["calibration"]["id"]  # merged with the dark map

    data = tmp_path / "data"
    seq: Sequencer

    def abort_at_5(p: Progress) -> None:
        if p.done == 5:
            seq.abort()

    seq = Sequencer(parse(text), data, progress=abort_at_5, operator=asked.append)
    with pytest.raises(ScanAborted):
        seq.run()
    dark = (data / dataset.DARK_MAP).read_bytes()
    asked.clear()
    Sequencer.resume(data, operator=asked.append).run()
    assert asked == []
    assert len(_records(data, "dark")) == 1 and (data / dataset.DARK_MAP).read_bytes() == dark
    assert dataset_bytes(data) == dataset_bytes(ref)
    assert (data / dataset.DARK_MAP).read_bytes() == (ref / dataset.DARK_MAP).read_bytes()
    assert not dataset.check(data).problems


def test_the_operator_is_asked_on_the_command_line(tmp_path: Path) -> None:
    """`filtercam scan` asks to switch the light off and on again; declining stops before anything is measured,
    with the data set resumable; the resume asks again and completes."""
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text(extra=DARK))
    data = tmp_path / "data"
    out = subprocess.run([*CLI, "scan", str(plan), "--out", str(data)], input="n\n", capture_output=True, text=True,
                         timeout=600)
    assert out.returncode != 0 and "switch the light source off" in out.stdout and "Traceback" not in out.stderr
    assert dataset.check(data).positions_done == 0 and not _records(data, "dark")
    out = subprocess.run([*CLI, "scan", "--resume", str(data)], input="y\ny\n", capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    assert "switch the light source off" in out.stdout and "switch the light source on again" in out.stdout
    assert dataset.check(data).complete and len(_records(data, "dark")) == 1
