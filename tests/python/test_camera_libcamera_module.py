# SPDX-License-Identifier: MIT
"""The libcamera backend is the module libfiltercam-libcamera.so beside filtercam._core: `import filtercam` does not
load libcamera (nor liblttng-ust); a libcamera: URI loads it; a missing module is a clear unsupported-camera error
and the other cameras keep working. Each case runs in a fresh interpreter (the module is loaded once per process)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import filtercam

LOADED = ("/libcamera.so", "/liblttng-ust")

PROBE = """
import sys
import filtercam
from filtercam.camera import list_cameras
from filtercam.camera_errors import CameraError

def loaded():
    return sorted({lib for lib in {LOADED!r} for line in open("/proc/self/maps") if lib in line})

print("import", loaded())
try:
    filtercam.Camera.open("libcamera:0")
except CameraError as e:
    print("open", type(e).__name__, e)
print("list", [c["uri"] for c in list_cameras()[0]])
print("after", loaded())
"""


def probe(env: dict[str, str]) -> list[str]:
    out = subprocess.run([sys.executable, "-c", PROBE.replace("{LOADED!r}", repr(LOADED))], capture_output=True,
                         text=True, timeout=120, env=env, check=True)
    return out.stdout.splitlines()


def test_the_module_sits_beside_the_extension() -> None:
    assert (Path(filtercam.__file__).parent / "libfiltercam-libcamera.so").is_file()


def test_import_does_not_load_libcamera_and_a_libcamera_uri_does() -> None:
    env = {k: v for k, v in os.environ.items() if k != "FILTERCAM_LIBCAMERA_MODULE"}
    env["LIBCAMERA_LOG_LEVELS"] = "*:ERROR"
    imported, opened, listed, after = probe(env)
    assert imported == "import []"
    # this machine has no libcamera camera: the module answered (the loader alone cannot count cameras)
    assert opened.startswith("open NoCameraError") and "0 cameras found" in opened
    assert "sim:" in listed
    assert "/libcamera.so" in after


def test_a_missing_module_is_unsupported_and_names_the_remedy(tmp_path: Path) -> None:
    missing = tmp_path / "libfiltercam-libcamera.so"
    env = dict(os.environ, FILTERCAM_LIBCAMERA_MODULE=str(missing))
    imported, opened, listed, after = probe(env)
    assert imported == "import []"
    assert opened.startswith("open CameraUnsupportedError")
    assert str(missing) in opened and "did not load" in opened and "FILTERCAM_LIBCAMERA_MODULE" in opened
    assert "sim:" in listed  # the other backends are unaffected
    assert after == "after []"
