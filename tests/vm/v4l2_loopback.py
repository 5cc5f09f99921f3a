# SPDX-License-Identifier: MIT
"""Inside the VM: the simulated sensor feeds v4l2loopback, and the host's V4L2 backend reads it like a camera.

The producer side is the simulated camera (`sim:`, a 12-bit sensor): its raw frames are written to the loopback node
(VIDIOC_S_FMT on the output queue, then write()) as Y12 (12 bits in 16-bit little-endian words, as they come) or
as Y16 (scaled to 16 bits, as a 16-bit sensor delivers). The reader is filtercam.camera on `v4l2:/dev/videoN`: it
negotiates the format at the producer's size, streams with mmap, and must deliver the producer's pixels unchanged,
with kernel timestamps between the write and the read; frames the reader falls behind on are counted as drops.

    v4l2_loopback.py /dev/videoN Y16|Y12
"""
from __future__ import annotations

import fcntl
import os
import struct
import sys
import time

import numpy as np

from filtercam.camera import Camera

VIDIOC_S_FMT = 0xC0D05605          # _IOWR('V', 5, struct v4l2_format), 208 bytes on 64-bit
V4L2_BUF_TYPE_VIDEO_OUTPUT = 2
V4L2_FIELD_NONE = 1
SHIFT = {"Y16": 4, "Y12": 0}        # the 12-bit sensor's values in each format's 16-bit words
W, H = 160, 120


def sensor_frames(n: int, fmt: str) -> list[np.ndarray]:
    """n raw frames of the simulated sensor in `fmt`, each marked with its index in its first pixel."""
    out = []
    with Camera.open(f"sim:?seed=3&width={W}&height={H}") as sim:
        sim.configure(exposure_us=20000)
        sim.start()
        for k, f in enumerate(sim.frames(n, timeout=60)):
            assert f.info.format == "Y12" and f.array.shape == (H, W), (f.info.format, f.array.shape)
            a = (f.array.astype(np.uint16) << SHIFT[fmt]).astype("<u2")
            a[0, 0] = k
            out.append(a)
    return out


def set_output_format(fd: int, fmt: str) -> None:
    fourcc = int.from_bytes(fmt.ljust(4).encode(), "little")
    pix = struct.pack("<12I", W, H, fourcc, V4L2_FIELD_NONE, 2 * W, 2 * W * H, 0, 0, 0, 0, 0, 0)
    fmt = struct.pack("<I4x", V4L2_BUF_TYPE_VIDEO_OUTPUT) + pix + bytes(200 - len(pix))
    fcntl.ioctl(fd, VIDIOC_S_FMT, bytearray(fmt))


def main() -> int:
    node, fmt = sys.argv[1], sys.argv[2]
    frames = sensor_frames(16, fmt)
    out = os.open(node, os.O_RDWR)
    set_output_format(out, fmt)
    os.write(out, frames[0].tobytes())  # the capture side offers a format once the producer has written
    with Camera.open(f"v4l2:{node}") as cam:
        names = {f["name"] for f in cam.formats()}
        print(f"loopback formats: {sorted(names)}; {cam.describe()}")
        assert fmt in names, names
        applied = cam.configure(format=fmt, width=W, height=H, buffers=4)
        print(f"configured: {applied}")
        assert applied["exposure_us"] is None  # v4l2loopback has no exposure control: free-run, said so
        cam.start()
        # In step: each frame written is read back unchanged, stamped between its write and its read.
        last_ts = 0
        for k in range(1, 8):
            t0 = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
            os.write(out, frames[k].tobytes())
            f = cam.read(timeout=30)
            t1 = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
            assert f is not None, f"frame {k} never arrived"
            if int(f.array[0, 0]) == 0 and k == 1:  # the priming frame, still queued: take the next
                f = cam.read(timeout=30)
                t1 = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
                assert f is not None
            assert f.info.format == fmt and f.array.dtype == np.uint16 and f.array.shape == (H, W)
            assert np.array_equal(f.array, frames[k]), f"frame {k}: pixels differ (first {int(f.array[0, 0])})"
            assert t0 <= f.info.timestamp_ns <= t1 and f.info.timestamp_ns > last_ts, (t0, f.info.timestamp_ns, t1)
            assert f.info.exposure_us is None and f.info.dropped_before == 0, f.info
            last_ts = f.info.timestamp_ns
        print("in step: 7 frames read unchanged, timestamps between write and read")
        # Injected drops: the reader stops reading while the producer writes 8 frames; the reader then gets the
        # newest ones, and the frames it never saw are counted as dropped, by the sequence numbers' gap.
        before = cam.stats()
        for k in range(8, 16):
            os.write(out, frames[k].tobytes())
        got = []
        while (f := cam.read(timeout=2)) is not None:
            got.append((int(f.array[0, 0]), f.info.dropped_before, f.info.sequence))
        after = cam.stats()
        print(f"after 8 unread writes: got (index, dropped_before, sequence) {got}; stats {before} -> {after}")
        assert got and got[-1][0] == 15, got
        seen = {k for k, _d, _s in got}
        missed = 8 - len(seen)
        assert missed > 0, "the loopback kept every frame: no drop was injected"
        assert after["dropped"] - before["dropped"] == missed, (missed, before, after)
        assert sum(d for _k, d, _s in got) == missed, got
        cam.stop()
    os.close(out)
    print(f"v4l2-loopback: {fmt} {W}x{H} from the simulated sensor: pixels, timestamps and {missed} drops: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
