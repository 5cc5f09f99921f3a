# SPDX-License-Identifier: MIT
"""filtercam._core HDR and calibration bindings: zero-copy maps, merge into caller-owned arrays, calibration files
read back by an independent OpenEXR reader, the bracket, response recovery, bad input as InputError."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

_core = pytest.importorskip("filtercam._core")

from filtercam.errors import InputError  # noqa: E402

W, H = 64, 48


def make_calibration() -> Any:
    cal = _core.Calibration(W, H, 100.0)
    cal.gain, cal.read_noise, cal.saturation = 2.0, 3.0, 60000.0
    return cal


def test_maps_are_views_of_the_calibration() -> None:
    cal = make_calibration()
    assert cal.black.shape == (H, W) and cal.black.dtype == np.float32
    cal.flat[3, 5] = 1.25
    assert cal.flat[3, 5] == np.float32(1.25)  # the same memory as the C struct
    assert float(cal.black.mean()) == 100.0 and int(cal.defect.sum()) == 0


def test_merge_writes_caller_arrays_and_matches_truth() -> None:
    cal = make_calibration()
    rng = np.random.default_rng(3)
    phi = np.full((H, W), 2e5, np.float32)
    phi[:, W // 2:] = 2e7  # saturates the long frame there
    times = [1e-4, 1e-3, 1e-2]
    frames = []
    for t in times:
        e = np.minimum(rng.poisson(phi * t), 30000)  # the full well clips the electrons
        v = 100 + 2 * e + 3 * rng.standard_normal((H, W))
        frames.append(np.clip(np.rint(v), 0, 65535).astype(np.uint16))
    irr = np.empty((H, W), np.float32)
    var = np.empty((H, W), np.float32)
    got_irr, got_var, stats = _core.hdr_merge(cal, frames, times, threads=2, out_irradiance=irr, out_variance=var)
    assert got_irr is irr and got_var is var
    assert stats["pixels"] == W * H and stats["saturated"] == 0
    z = (irr - phi) / np.sqrt(var)
    assert abs(float(z.mean())) < 0.1 and 0.8 < float(z.var()) < 1.2


def test_merge_bad_input_is_input_error() -> None:
    cal = make_calibration()
    with pytest.raises(InputError, match="frame 0"):
        _core.hdr_merge(cal, [np.zeros((H, W + 1), np.uint16)], [1e-3])
    with pytest.raises(InputError, match="one exposure per frame"):
        _core.hdr_merge(cal, [np.zeros((H, W), np.uint16)], [1e-3, 2e-3])
    with pytest.raises(InputError, match="exposure"):
        _core.hdr_merge(cal, [np.zeros((H, W), np.uint16)], [0.0])


def test_calibration_file_read_by_openexr(tmp_path: Path) -> None:
    openexr = pytest.importorskip("OpenEXR")
    cal = make_calibration()
    cal.dark_rate[:] = np.arange(W * H, dtype=np.float32).reshape(H, W) * 1e-3
    cal.defect[2, 2] = 1
    path = tmp_path / "cam.exr"
    cal.save(str(path), '{"camera": "sim:"}')
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["id"] == cal.id and side["camera"] == "sim:" and side["gain_dn_per_e"] == 2.0
    with openexr.File(str(path)) as f:
        channels = f.channels()
        assert np.array_equal(channels["dark_rate"].pixels, cal.dark_rate)
        assert int(channels["defect"].pixels[2, 2]) == 1
        assert f.header()["filtercamCalibrationId"] == cal.id
    back = _core.Calibration.load(str(path))
    assert back.id == cal.id and np.array_equal(back.dark_rate, cal.dark_rate) and back.gain == 2.0
    with pytest.raises(InputError, match=".exr"):
        cal.save(str(tmp_path / "cam.tif"))


def test_bracket_covers_range() -> None:
    cal = make_calibration()
    times, covered = _core.bracket_plan(cal, 1e3, 1e8)
    assert covered and len(times) == 4 and times == sorted(times)
    lo = 0.02 * (60000 - 100) / (2.0 * np.asarray(times))
    hi = 0.8 * (60000 - 100) / (2.0 * np.asarray(times))
    for phi in np.geomspace(1e3, 1e8, 200):
        assert np.any((phi >= lo * (1 - 1e-9)) & (phi <= hi * (1 + 1e-9)))


def test_response_recovery_of_a_gamma_camera() -> None:
    rng = np.random.default_rng(4)
    phi = 10 ** rng.uniform(1, 3, 200)
    times = [0.05 * 2**i for i in range(8)]
    codes = np.array([np.clip(np.rint(255 * (phi * t / 1000) ** (1 / 2.2)), 0, 255) for t in times], np.uint16)
    curve = np.asarray(_core.response_recover(codes, times, 256))
    z = np.arange(30, 231)
    assert np.max(np.abs(np.exp(curve[z] - curve[128]) / (z / 128.0) ** 2.2 - 1)) < 0.03
    table = _core.response_table(curve, 0, 255)
    assert table.shape == (256,) and table[0] == 0.0 and abs(table[255] - 255.0) < 1e-3
