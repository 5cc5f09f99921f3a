# SPDX-License-Identifier: MIT
"""Scans on the in-process simulator: plan → sequencer → data set → light field; the propagated variance against
the noise-free truth; bad input; a full disk."""
from __future__ import annotations

import os
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from scan_support import cli, dataset_bytes, plan_text

from filtercam import exr
from filtercam.errors import InputError
from filtercam.optics.reconstruct import reconstruct
from filtercam.scan import dataset, lightfield
from filtercam.scan.journal import Journal
from filtercam.scan.plan import check_lines, parse
from filtercam.scan.sequencer import Progress, ScanAborted, Sequencer
from filtercam.scan.simulated import SimulatedCamera


def _scan(folder: Path, text: str) -> Sequencer:
    seq = Sequencer(parse(text), folder)
    seq.run()
    return seq


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_full_scan_matches_the_noise_free_truth_within_the_propagated_variance(tmp_path: Path, mode: str) -> None:
    text = plan_text(width=32, height=24, grid=5, seed=3)
    _scan(tmp_path, text, )
    rep = dataset.check(tmp_path)
    assert rep.complete and not rep.problems and rep.positions_done == 50
    lf = lightfield.reconstruct_dataset(tmp_path, mode)  # type: ignore[arg-type]
    # the truth: the same simulated camera without noise, combined and reconstructed the same way
    sp = parse(text)
    cam = SimulatedCamera(sp)
    manifest = dataset.read_manifest(tmp_path)
    weights = {p["name"]: (p["sign"], p["weight"]) for p in manifest["passes"]}
    clean = np.zeros((5, 5, 24, 32))
    for pos in manifest["positions"]:
        sign, w = weights[pos["pass"]]
        x, y = exr.header(tmp_path / pos["file"]).attr("filtercam:head_mm", "doublevector")
        clean[pos["m"], pos["n"]] += sign * w / 4.0 * cam.clean(pos["pass"], x, y)  # h = 2 mm
    truth = reconstruct(clean.astype(np.float32), lightfield.geometry_of(manifest), basis="hat",
                        mode=mode).values  # type: ignore[arg-type]
    assert lf.variance is not None
    ok = np.isfinite(lf.values) & np.isfinite(truth)
    r = (lf.values[ok].astype(np.float64) - truth[ok]) / np.sqrt(lf.variance[ok].astype(np.float64))
    assert r.size >= 19000
    assert abs(r.mean()) < 0.02, r.mean()
    assert abs(r.var() - 1.0) < 0.1, r.var()


def test_light_field_file_and_previews(tmp_path: Path) -> None:
    data = tmp_path / "scan"
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text())
    out = cli("scan", plan, "--out", data)
    assert out.returncode == 0, out.stderr
    out = cli("dataset", "check", data)
    assert out.returncode == 0 and "18 of 18 position-passes verified; complete" in out.stdout
    out = cli("reconstruct", data)
    assert out.returncode == 0, out.stderr
    h = exr.header(data / "lightfield_exact.exr")
    assert (h.width, h.height) == (3 * 8, 3 * 6)
    assert h.channels == {"L": "float", "var": "float"}
    assert tuple(h.attr("filtercam:positions", "v2i")) == (3, 3)
    assert h.attr("filtercam:positions_x_mm", "doublevector") == [-2.0, 0.0, 2.0]
    # written row by row by a stream along y on transposed images; the in-memory reconstruction streams along x:
    # the same bits (the reconstruction treats both axes alike)
    lf = lightfield.reconstruct_dataset(data, "exact")
    assert lf.variance is not None
    mosaic, var = exr.read(data / "lightfield_exact.exr", [("L", "float"), ("var", "float")])
    assert mosaic[6 * 2 + 1, 8 * 1 + 5] == lf.values[1, 2, 1, 5]
    for written, values in ((mosaic, lf.values), (var, lf.variance)):
        assert np.array_equal(written, values.transpose(1, 2, 0, 3).reshape(3 * 6, 3 * 8), equal_nan=True)
    out = cli("reconstruct", data, "--mode", "approx")
    assert out.returncode == 0, out.stderr
    assert exr.header(data / "lightfield_approx.exr").channels == {"L": "float", "var": "float"}
    for png in ("preview_mosaic.png", "preview_view.png"):
        assert (data / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if shutil.which("exrheader"):
        subprocess.run(["exrheader", str(data / "lightfield_exact.exr")], check=True, capture_output=True)


def test_plan_check_prints_volume_and_duration(tmp_path: Path) -> None:
    lines = "\n".join(check_lines(parse(plan_text())))
    assert "3 x 3 positions" in lines and "offset, open" in lines
    assert "18 OpenEXR files" in lines and "duration      at least" in lines


@pytest.mark.parametrize("extra, message", [
    ('order = "zigzag"', "scan.order must be one of 'serpentine', 'raster', got 'zigzag'"),
    ('colour = 1', "unknown key(s) in [scan]: colour (allowed:"),
    ('grid = [1, 5]', "scan.grid must be [nx, ny] with integers in [2, 1000]"),
    ('origin_mm = [3, 60]', "outside its travel 1 .. 120 mm"),
    ('travel_mm = [40, 120]', "outside its travel 1 .. 40 mm"),
    ('camera = "v4l2:/dev/video0"', 'needs scan.camera_calibration = "FILE.exr"'),
    ('camera = "usb:0"', "must be 'sim:' or a 'v4l2:…' / 'libcamera:…' URI"),
    ('controller = "usb"', "follows only the in-process simulated controller"),
    ('camera_calibration = "cal.exr"', "is for a real camera"),
    ('camera_trigger = "sometimes"', "scan.camera_trigger must be one of 'external', 'pulse-width', 'free-run'"),
    ('split = "posneg"', "cannot be simulated yet"),
    ('calibration = ["flat"]', "scan.calibration must be a list of steps from 'dark', got ['flat']"),
    ('light_off = "candle"', "scan.light_off must be one of 'prompt', 'aux', got 'candle'"),
    ('dark_frames = 1', "scan.dark_frames must be an integer in [2, 10000], got 1"),
    ('calibration = ["dark"]\nlight_off = "aux"\nlight_output = 0', "is the filter slide's aux output"),
])
def test_bad_plans_name_the_key(extra: str, message: str) -> None:
    with pytest.raises(InputError) as e:
        parse(plan_text(extra=extra))
    assert message in str(e.value)


def test_bad_input_on_the_command_line(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text("[sensor\n")
    out = cli("plan", "--check", plan)
    assert out.returncode == 2 and "is not valid TOML" in out.stderr and "Traceback" not in out.stderr
    plan.write_text(plan_text())
    other = tmp_path / "other.toml"
    other.write_text(plan_text(seed=2))
    data = tmp_path / "scan"
    assert cli("scan", plan, "--out", data).returncode == 0
    before = dataset_bytes(data)
    out = cli("scan", other, "--out", data)
    assert out.returncode == 2 and "already holds another scan" in out.stderr
    out = cli("scan", plan, "--out", data)
    assert out.returncode == 2 and "filtercam scan --resume" in out.stderr
    assert dataset_bytes(data) == before
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("x")
    out = cli("scan", plan, "--out", junk)
    assert out.returncode == 2 and "not empty and holds no scan" in out.stderr
    out = cli("dataset", "info", junk)
    assert out.returncode == 2 and "not a filtercam data set" in out.stderr


def test_a_v4l2_camera_that_is_not_there_is_a_clear_error(tmp_path: Path) -> None:
    """The real-camera path of `filtercam scan`: the plan names a V4L2 node and its calibration; with no such node
    the scan stops before anything is written, naming the camera (the core itself is tested over the V4L2 backend's
    ioctl fake in ctest host.scan.sequencer)."""
    from filtercam import _core

    cal = _core.Calibration(8, 6, 60.0)
    cal.save(str(tmp_path / "cal.exr"))
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text(extra=f'camera = "v4l2:/dev/video-none"\ncamera_calibration = "{tmp_path / "cal.exr"}"'))
    data = tmp_path / "scan"
    out = cli("scan", plan, "--out", data)
    assert out.returncode == 4 and "/dev/video-none" in out.stderr and "Traceback" not in out.stderr, out.stderr
    assert not (data / dataset.MANIFEST).exists()


def test_raw_frames_are_kept_and_checked(tmp_path: Path) -> None:
    """raw_frames = true: each position's bracket as raw DN beside its image (a two-exposure bracket here); the
    merged irradiance is the frames' calibrated mean (no pixel saturates); check verifies them, a flipped bit is
    found."""
    extra = "raw_frames = true"
    text = plan_text(extra=extra).replace("times_us = [1000]", "times_us = [250, 1000]")
    _scan(tmp_path, text)
    with Journal(tmp_path / dataset.JOURNAL) as j:
        rec = [r for r in j.records() if r["event"] == "position"][0]
    raw0, raw1 = exr.read(tmp_path / rec["raw_file"], [("raw0", "uint"), ("raw1", "uint")])
    h = exr.header(tmp_path / rec["raw_file"])
    assert h.attr("filtercam:exposures_s", "doublevector") == [250e-6, 1000e-6]
    assert raw0.shape == (6, 8) and 60 <= raw0.min() and raw1.max() < 65535
    # 4x the exposure: 4x the signal above the black level (60 DN), to within the shot noise
    s0, s1 = raw0.astype(np.float64) - 60, raw1.astype(np.float64) - 60
    bright = s1 > 1000
    assert bright.any() and np.allclose(s1[bright] / s0[bright], 4.0, rtol=0.2)
    assert dataset.check(tmp_path).problems == []
    victim = tmp_path / rec["raw_file"]
    data = bytearray(victim.read_bytes())
    data[-3] ^= 1
    victim.write_bytes(bytes(data))
    assert dataset.check(tmp_path).problems == [f"{rec['raw_file']}: contents differ from what was written "
                                                "(SHA-256 mismatch)"]


def test_damaged_file_is_found_by_check(tmp_path: Path) -> None:
    _scan(tmp_path, plan_text())
    victim = tmp_path / "positions" / "open" / "m001_n001.exr"
    data = bytearray(victim.read_bytes())
    data[-5] ^= 1
    victim.write_bytes(bytes(data))
    rep = dataset.check(tmp_path)
    assert rep.problems == ["positions/open/m001_n001.exr: contents differ from what was written (SHA-256 mismatch)"]
    out = cli("dataset", "check", tmp_path)
    assert out.returncode != 0 and "SHA-256 mismatch" in out.stdout


def test_abort_leaves_a_resumable_data_set(tmp_path: Path) -> None:
    ref = tmp_path / "ref"
    _scan(ref, plan_text())
    data = tmp_path / "data"
    seq = Sequencer(parse(plan_text()), data, progress=lambda p: seq.abort() if p.done == 5 else None)
    with pytest.raises(ScanAborted, match=f"filtercam scan --resume {data}"):
        seq.run()
    rep = dataset.check(data)
    # the fifth position is reported while the sixth's move runs (its frames are matched meanwhile): the sixth is
    # the current position, and an abort lets it finish
    assert not rep.problems and rep.positions_done == 6 and not rep.complete
    Sequencer.resume(data).run()
    assert dataset_bytes(data) == dataset_bytes(ref)


def test_a_writer_failure_ends_the_scan_with_that_error_and_resumes(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """The writer runs on the C core's worker thread: its exception (here a full disk at the sixth file) ends the
    run, reaches the caller as itself, and leaves the five positions before it journaled; a resume completes the
    data set bit-identical to an uninterrupted one."""
    ref = tmp_path / "ref"
    _scan(ref, plan_text())
    data = tmp_path / "data"
    real = exr.write
    calls: list[Path] = []

    def full_at_sixth(path: Path, *args: object, **kwargs: object) -> None:
        calls.append(path)
        if len(calls) == 6:
            raise exr.DiskFullError(f"{path}: No space left on device")
        real(path, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(exr, "write", full_at_sixth)
    with pytest.raises(exr.DiskFullError, match="No space left on device"):
        Sequencer(parse(plan_text()), data).run()
    monkeypatch.setattr(exr, "write", real)
    rep = dataset.check(data)
    assert not rep.problems and rep.positions_done == 5 and not rep.complete
    Sequencer.resume(data).run()
    assert dataset_bytes(data) == dataset_bytes(ref)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root")
def test_full_disk_stops_cleanly_and_resumes(tmp_path: Path) -> None:
    ref = tmp_path / "ref"
    _scan(ref, plan_text())
    mnt = tmp_path / "small"
    mnt.mkdir()
    need = sum(len(b) for b in dataset_bytes(ref).values())
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={need // 2}", "tmpfs", str(mnt)], check=True)
    try:
        data = mnt / "scan"
        plan = tmp_path / "plan.toml"
        plan.write_text(plan_text())
        out = cli("scan", plan, "--out", data)
        assert out.returncode != 0 and "No space left on device" in out.stderr and "Traceback" not in out.stderr
        rep = dataset.check(data)
        assert not rep.problems and 0 < rep.positions_done < 18
        assert not list(data.rglob(".*.tmp"))
        subprocess.run(["mount", "-o", "remount,size=16m", str(mnt)], check=True)
        out = cli("scan", "--resume", data)
        assert out.returncode == 0, out.stderr
        assert dataset_bytes(data) == dataset_bytes(ref)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_film_change_by_prompt_comes_after_the_last_film_is_written(tmp_path: Path) -> None:
    """pass_change = "prompt": the operator is asked for each film; when asked for the second, every file of the
    first is already on disk (the core drained its writer), and the journal records each pass before its files."""
    asked: list[tuple[str, int]] = []

    def change_film(name: str) -> None:
        asked.append((name, len(list((tmp_path / "positions").rglob("*.exr")))))

    Sequencer(parse(plan_text(extra='pass_change = "prompt"')), tmp_path, change_film=change_film).run()
    assert asked == [("offset", 0), ("open", 9)]
    with Journal(tmp_path / dataset.JOURNAL) as j:
        events = [(r["event"], r.get("name", r.get("pass"))) for r in j.records()]
    assert events.index(("pass", "open")) == events.index(("position", "offset")) + 9
    assert dataset.check(tmp_path).complete


def test_pause_holds_between_positions(tmp_path: Path) -> None:
    seen: list[tuple[str, int]] = []
    seq: Sequencer
    held = threading.Event()

    def unpause() -> None:
        for _ in range(3000):  # bounded: until the core holds
            if seq.state() == "paused":
                break
            held.wait(0.01)
        # the count at the hold: the third position, under way when the second was reported, and no other
        seen.append((seq.state(), seq.measured))
        seq.unpause()

    def on_progress(p: Progress) -> None:
        if p.done == 2 and not seen:
            seq.pause()
            threading.Thread(target=unpause).start()

    seq = Sequencer(parse(plan_text()), tmp_path, progress=on_progress)
    seq.run()
    assert seen == [("paused", 3)]
    assert dataset.check(tmp_path).complete
