# SPDX-License-Identifier: MIT
"""v4l2loopback scenario helper (inside the VM).

    loopback_feed.py make FILE W H N     N frames of the simulated sensor (sim: camera, 16-bit) into FILE, raw Y16
    loopback_feed.py check DEV FILE W H N   read frames from DEV with the host's V4L2 backend and check them
    loopback_feed.py stop DEV PID W H       frames flow, then the producer PID is killed: a clear timeout error

A frame's first row carries its index in the file (pixel 0), so the reader checks order and content against the
file: v4l2-ctl streams FILE into the loopback's output side in a loop.

v4l2loopback has no exposure control, and the host's V4L2 backend refuses to configure a free-running camera whose
exposure it cannot set; in pulse-width trigger mode the exposure is the trigger pulse and no control is used, so
the reader configures that mode (the loopback delivers frames whatever the mode).
"""
from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np

from filtercam.camera import Camera


def make(path: str, w: int, h: int, n: int) -> None:
    frames = []
    with Camera.open(f"sim:?seed=3&width={w}&height={h}") as cam:
        cam.configure(width=w, height=h, exposure_us=20000)
        cam.start()
        for i, f in enumerate(cam.frames(n, timeout=10.0)):
            a = np.array(f.array, dtype="<u2")
            assert a.shape == (h, w), a.shape
            a[0, 0] = i  # the frame's index
            frames.append(a)
    with open(path, "wb") as out:
        for a in frames:
            out.write(a.tobytes())
    print(f"make: {n} frames {w}x{h} of the simulated sensor, mean {np.mean(frames):.1f} DN")


def check(dev: str, path: str, w: int, h: int, n: int) -> None:
    ref = np.fromfile(path, dtype="<u2").reshape(n, h, w)
    with Camera.open(f"v4l2:{dev}") as cam:
        names = [f["name"] for f in cam.formats()]
        print("formats:", names)
        applied = cam.configure(format="Y16", width=w, height=h, buffers=4, trigger="pulse-width")
        print("configured:", applied)
        cam.start()
        seqs, stamps, matched = [], [], 0
        for f in cam.frames(3 * n, timeout=10.0):
            a = np.asarray(f.array)
            idx = int(a[0, 0])
            assert a.shape == (h, w) and 0 <= idx < n, (a.shape, idx)
            assert np.array_equal(a, ref[idx]), f"frame {f.info.sequence} differs from file frame {idx}"
            matched += 1
            seqs.append(f.info.sequence)
            stamps.append(f.info.timestamp_ns)
        now = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    assert matched == 3 * n
    assert all(b > a for a, b in zip(seqs, seqs[1:])), seqs
    assert all(b > a for a, b in zip(stamps, stamps[1:])) and 0 < now - stamps[-1] < 60e9, stamps
    print(f"check: {matched} frames equal to the simulated sensor's, sequences {seqs[0]}..{seqs[-1]}, "
          f"timestamps increasing (CLOCK_MONOTONIC)")


def stop(dev: str, pid: int, w: int, h: int) -> None:
    from filtercam.camera_errors import CameraTimeoutError

    with Camera.open(f"v4l2:{dev}") as cam:
        cam.configure(format="Y16", width=w, height=h, buffers=4, trigger="pulse-width")
        cam.start()
        assert len(list(cam.frames(2, timeout=10.0))) == 2
        os.kill(pid, signal.SIGTERM)  # the source goes away mid-stream
        try:
            for _ in range(16):  # frames already queued may still arrive
                next(iter(cam.frames(1, timeout=3.0)))
            raise AssertionError("frames kept coming after the producer stopped")
        except CameraTimeoutError as e:
            print(f"stop: after the producer went away: {type(e).__name__}: {e}")


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "stop":
        stop(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]))
    elif cmd == "make":
        make(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]))
    else:
        check(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6]))
