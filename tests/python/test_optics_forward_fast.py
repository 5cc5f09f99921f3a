# SPDX-License-Identifier: MIT
"""filtercam.optics.forward image_tol: interpolated images (the default) against every pixel computed, and bad input."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import bases, forward  # noqa: E402


def test_interpolated_matches_exact() -> None:
    head = forward.Head(h=4.0, d=30.0)
    sensor = forward.Sensor(60, 40, 0.015)
    dual, _ = bases.dual("bell", kind="compact", half_width=1.0, degree=1, refine=2)
    flt = forward.Filter.dual(dual)
    led = forward.LED(forward.Pose((0.5, -0.3, 30.0), (0.1, 0.0, -1.0)), 2.0, 5.0, 0.5)
    for pixel in ("centre", "average"):
        fast = forward.irradiance(led, head, flt, sensor, pixel=pixel, threads=2)  # type: ignore[arg-type]
        exact = forward.irradiance(led, head, flt, sensor, pixel=pixel, threads=2, image_tol=0.0)  # type: ignore[arg-type]
        assert np.abs(fast - exact).max() <= 1e-5 * np.abs(exact).max()
    gt = forward.ground_truth(led, head, flt, sensor, threads=2)
    gt_exact = forward.ground_truth(led, head, flt, sensor, threads=2, image_tol=0.0)
    assert np.abs(gt - gt_exact).max() <= 1e-5 * np.abs(gt_exact).max()
    with pytest.raises(InputError, match="image_tol"):
        forward.irradiance(led, head, flt, sensor, image_tol=-1.0)
