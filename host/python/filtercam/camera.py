# SPDX-License-Identifier: MIT
"""filtercam.Camera: raw frames from V4L2, libcamera and simulated cameras, as numpy arrays with their metadata.

    with Camera.open("v4l2:/dev/video0") as cam:
        cam.configure(format="Y10P", exposure_us=5000, gain=1.0)
        cam.start()
        frame = cam.read(timeout=2.0)
        print(frame.array.shape, frame.info.sequence, frame.info.exposure_us)

`frame.array` is a read-only view of the driver's buffer (no copy for 8-bit and 16-bit wire formats; MIPI-packed
ones are unpacked in C). The buffer returns to the driver when the last array referring to it is garbage
collected: hold frames briefly, or keep `frame.array.copy()`. The wait in `read` releases the GIL and wakes for
Ctrl-C. URIs and backends: docs/camera.md.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np
import numpy.typing as npt

from filtercam.camera_errors import CameraUnsupportedError


def _core() -> Any:
    from filtercam import _core as core

    return core


@dataclass(frozen=True)
class FrameInfo:
    """Metadata of one frame (units in the names; times are host CLOCK_MONOTONIC unless said otherwise)."""

    sequence: int
    dropped_before: int        # frames lost immediately before this one
    renumbered: bool           # the driver numbered it not after the previous frame: sequence is the previous + 1
    late: bool                 # delivered later than late_us after its exposure ended
    error: bool                # the driver flagged the buffer as corrupted
    timestamp_ns: int
    timestamp_eof: bool        # the timestamp marks the end of the frame, not the start of exposure
    controller_us: int | None  # the same instant on the attached controller's clock
    controller_bound_us: float | None
    exposure_us: float | None  # None: the camera has no exposure control (it free-runs at its own timing)
    gain: float
    gain_raw: int
    black_level: float
    bits: int
    white_level: int
    trigger_index: int | None  # simulator: the controller's trigger pulse
    head_mm: tuple[float, float, float, float]
    format: str
    zero_copy: bool


@dataclass(frozen=True)
class Frame:
    """A frame: the pixels (rows × columns) and the metadata."""

    array: npt.NDArray[Any]
    info: FrameInfo


def list_cameras() -> tuple[list[dict[str, Any]], str]:
    """Every camera (dicts: uri, name, driver, bus, backend) and a note naming backends that could not list."""
    cams, note = _core().camera_list()
    return list(cams), str(note)


class Camera:
    """An open camera. Open with :meth:`Camera.open`; use as a context manager."""

    def __init__(self, handle: Any, gantry: Any = None) -> None:
        self._h = handle
        self._gantry = gantry  # kept alive while frame times are mapped to its clock

    @classmethod
    def open(cls, uri: str, *, gantry: Any = None) -> "Camera":
        """Open `uri` (v4l2:/dev/videoN, libcamera:<id or index>, sim:[?options]). With `gantry` (a
        filtercam.Gantry) frame times are mapped to its controller's clock, and a simulated camera follows that
        simulated controller's trigger and head position."""
        cam = cls(_core().CameraHandle(uri), gantry)
        if gantry is not None:
            try:
                cam._h.attach_controller(gantry._h.address)
            except BaseException:
                cam.close()
                raise
        return cam

    def close(self) -> None:
        """Stop streaming; the device closes once no frame refers to it any more."""
        self._h.close()

    def __enter__(self) -> "Camera":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> dict[str, Any]:
        return dict(self._h.describe())

    def formats(self) -> list[dict[str, Any]]:
        """Raw formats with their sizes: name, fourcc, layout, packing, bits, width and height (min, max, step)."""
        return list(self._h.formats())

    def ranges(self) -> dict[str, Any]:
        """Exposure (min, max, step) µs, gain (min, max), trigger modes, largest queue depth."""
        return dict(self._h.ranges())

    def configure(self, *, format: str | int | None = None, width: int = 0, height: int = 0, buffers: int = 4,
                  trigger: str = "free-run", exposure_us: float | None = None, gain: float = 1.0,
                  late_us: int = 200000) -> dict[str, Any]:
        """Negotiate format and size, set the trigger mode, exposure and gain (auto modes off), allocate the
        queue. exposure_us None keeps the camera's current exposure (a camera without an exposure control then
        free-runs; asking such a camera for an exposure raises CameraUnsupportedError). Returns what the camera
        applied (its exposure_us None when the camera has no exposure control)."""
        return dict(self._h.configure(self._fourcc(format), width, height, buffers, trigger,
                                      0.0 if exposure_us is None else exposure_us, gain, late_us))

    def _fourcc(self, format: str | int | None) -> int:
        if format is None:
            return 0
        if isinstance(format, int):
            return format
        for f in self.formats():
            if f["name"] == format:
                return int(f["fourcc"])
        names = ", ".join(sorted({str(f["name"]) for f in self.formats()})) or "none"
        raise CameraUnsupportedError(
            f"camera {self.describe()['uri']}: format {format} is not offered; offered: {names}")

    def set_exposure(self, exposure_us: float) -> None:
        self._h.set_exposure(exposure_us)

    def set_gain(self, gain: float) -> None:
        self._h.set_gain(gain)

    def set_trigger(self, mode: str) -> None:
        self._h.set_trigger(mode)

    def start(self) -> None:
        self._h.start()

    def stop(self) -> None:
        self._h.stop()

    def read(self, timeout: float | None = 5.0) -> Frame | None:
        """The next frame, or None after `timeout` seconds (None: wait for ever)."""
        got = self._h.dequeue(-1 if timeout is None else max(0, int(timeout * 1000)))
        if got is None:
            return None
        array, info = got
        return Frame(array, FrameInfo(**info))

    def frames(self, count: int, timeout: float | None = 5.0) -> Iterator[Frame]:
        """`count` frames; a timeout raises CameraTimeoutError (a frame that never came is not skipped)."""
        from filtercam.camera_errors import CameraTimeoutError

        for _ in range(count):
            frame = self.read(timeout)
            if frame is None:
                raise CameraTimeoutError(f"camera {self.describe()['uri']}: no frame within {timeout} s")
            yield frame

    def stats(self) -> dict[str, int]:
        """Delivered, dropped, renumbered, late, errors and requeued frames since the last start."""
        return dict(self._h.stats())

    def sim_irradiance(self) -> npt.NDArray[np.float64] | None:
        """Simulated camera: the noise-free irradiance (W/m²) of the last frame read; None for real cameras."""
        out = self._h.sim_irradiance()
        return None if out is None else np.asarray(out)
