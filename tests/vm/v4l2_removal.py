# SPDX-License-Identifier: MIT
"""Inside the VM: the V4L2 device goes away mid-stream (vivid's platform device unbound from its driver, as an
unplugged camera's driver would remove it). The backend must say the camera is gone, as an error the caller can
catch, not hang, not crash, and not hand out stale frames.

    v4l2_removal.py /dev/videoN vivid.0
"""
from __future__ import annotations

import sys
from pathlib import Path

from filtercam.camera import Camera
from filtercam.errors import FiltercamError


def main() -> int:
    node, platform_dev = sys.argv[1], sys.argv[2]
    with Camera.open(f"v4l2:{node}") as cam:
        cam.configure(format="Y16", width=640, height=480, buffers=3)
        cam.start()
        for f in cam.frames(2, timeout=60):
            assert f.array.shape == (480, 640), f.array.shape
        print("streaming: 2 frames; unbinding", platform_dev)
        Path("/sys/bus/platform/drivers/vivid/unbind").write_text(platform_dev)
        try:
            for _ in range(20):  # frames already done before the removal may still come; then the error
                if cam.read(timeout=10) is None:
                    raise AssertionError("a read timed out instead of reporting the removal")
            raise AssertionError("the stream went on after the device was removed")
        except FiltercamError as e:
            print(f"after removal: {type(e).__name__}: {e}")
            assert "gone" in str(e) and node in str(e), e
    print("v4l2 removal mid-stream: a clear error")
    return 0


if __name__ == "__main__":
    sys.exit(main())
