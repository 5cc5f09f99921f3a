# SPDX-License-Identifier: MIT
"""filtercam.Camera over the simulated camera (and the V4L2 error paths): zero-copy frames and their lifetime,
bit-identical frames per seed, triggered capture from the simulated controller with the GIL released, errors."""
from __future__ import annotations

import threading
import time
from typing import Iterator

import numpy as np
import pytest
from gantry_support import configure

from filtercam.camera import Camera, Frame, list_cameras
from filtercam.camera_errors import CameraInputError, CameraStateError, CameraUnsupportedError, NoCameraError
from filtercam.gantry import Gantry

SMALL = "sim:?width=48&height=32&pitch_um=20&order=3"


def test_list_has_the_simulator() -> None:
    cams, _note = list_cameras()
    assert any(c["uri"] == "sim:" and c["backend"] == "sim" for c in cams)


def grab(uri: str, n: int) -> list[np.ndarray]:
    with Camera.open(uri) as cam:
        cam.configure(exposure_us=20000, buffers=2)
        cam.start()
        return [f.array.copy() for f in cam.frames(n)]


def test_frames_zero_copy_and_seeded() -> None:
    with Camera.open(SMALL + "&seed=4") as cam:
        applied = cam.configure(exposure_us=20000)
        assert (applied["width"], applied["height"], applied["format"]) == (48, 32, "Y12")
        cam.start()
        f = cam.read()
        assert f is not None
        assert f.array.dtype == np.uint16 and f.array.shape == (32, 48)
        assert not f.array.flags.writeable and f.info.zero_copy
        assert f.info.exposure_us == 20000 and f.info.bits == 12 and f.info.black_level == 60
        irr = cam.sim_irradiance()
        assert irr is not None and irr.shape == (32, 48) and irr.max() > 0
        # The LED's light is in the frame: its mean signal follows the irradiance (QE, pixel area, K).
        assert float(f.array.mean()) - 60 > 5
    a, b, c = grab(SMALL + "&seed=9", 2), grab(SMALL + "&seed=9", 2), grab(SMALL + "&seed=10", 2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], a[1]) and not np.array_equal(a[0], c[0])


def test_exposure_not_given_keeps_the_cameras_own() -> None:
    with Camera.open(SMALL) as cam:
        cam.configure(exposure_us=3000)
        applied = cam.configure()  # no exposure asked for: the camera keeps its current one, read back
        assert applied["exposure_us"] == 3000
        cam.start()
        f = cam.read()
        assert f is not None and f.info.exposure_us == 3000


def test_buffers_return_when_arrays_go() -> None:
    with Camera.open(SMALL) as cam:
        cam.configure(buffers=2)
        cam.start()
        f1, f2 = cam.read(), cam.read()
        assert f1 is not None and f2 is not None
        with pytest.raises(CameraStateError, match="release frames"):
            cam.read(timeout=0.1)
        view = f2.array[3:5]
        del f2  # the view still holds the buffer
        with pytest.raises(CameraStateError):
            cam.read(timeout=0.1)
        del view
        assert cam.read() is not None  # buffer returned when the last array referring to it went
        kept = f1.array
        values = kept.copy()
    assert np.array_equal(kept, values)  # still valid after close: the camera closes once frames are gone
    del kept, f1


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(NoCameraError, match=r"v4l2:/dev/video99.*camera list"):
        Camera.open("v4l2:/dev/video99")
    with pytest.raises(CameraInputError, match="v4l2:/dev/videoN"):
        Camera.open("webcam")
    with pytest.raises(CameraInputError, match="colour"):
        Camera.open("sim:?colour=red")
    with Camera.open(SMALL) as cam:
        with pytest.raises(CameraInputError, match=r"outside the camera's range 1 \.\. 6e\+07"):
            cam.configure(exposure_us=1e9)
        with pytest.raises(CameraUnsupportedError, match="Y16 is not offered"):
            cam.configure(format="Y16")
        with pytest.raises(CameraUnsupportedError, match="simulated controller"):
            cam.configure(trigger="pulse-width")
        with pytest.raises(CameraStateError, match="not configured"):
            cam.start()


@pytest.fixture
def gantry() -> Iterator[Gantry]:
    with Gantry.open(transport="sim", heartbeat_ms=0) as g:
        yield g


def test_pulse_width_frames_from_the_controller(gantry: Gantry) -> None:
    configure(gantry)
    gantry.home()
    gantry.move({0: 30.0, 1: 20.0})
    with Camera.open(SMALL, gantry=gantry) as cam:
        cam.configure(trigger="pulse-width", buffers=4)
        cam.start()
        got: list[Frame] = []

        def reader() -> None:
            got.extend(cam.frames(3, timeout=20))

        t = threading.Thread(target=reader)
        t.start()
        time.sleep(0.2)  # the reader waits in C with the GIL released, so this thread can fire the trigger
        gantry.trigger(width_us=3000, count=3, interval_us=20000)
        t.join(30)
        assert len(got) == 3
        assert [f.info.sequence for f in got] == [0, 1, 2]
        for f in got:
            info = f.info
            assert abs(info.exposure_us - 3000) < 50 and info.dropped_before == 0
            assert info.trigger_index is not None and info.controller_us is not None
            assert abs(info.head_mm[0] - 30.0) < 1 / 80 and abs(info.head_mm[1] - 20.0) < 1 / 80
        times = [f.info.controller_us for f in got]
        assert None not in times
        assert [b - a for a, b in zip(times, times[1:])] == [20000, 20000]  # type: ignore[operator]
        got.clear()  # release the frames (and their buffers) before the camera closes
