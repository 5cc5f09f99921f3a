# SPDX-License-Identifier: MIT
"""fcfiles is the layer below the firmware build's tools and the host package: standard library only, the one
Python definition of the firmware file formats, and the tools run from it alone (no host package on sys.path)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from firmware_support import REPO, dfu_of, fixture_flat

import fcfiles
import filtercam.errors
import filtercam.firmware.errors
from fcfiles import errors, image_header
from filtercam.protocol_table import BoardType

TOOLS = REPO / "firmware" / "tools"
# Run a tool with no site-packages (-S): it sees the standard library and what it puts on sys.path itself. Prints
# the exit code and which top-level modules of the host side got imported.
PROBE = """
import runpy, sys
sys.argv = [sys.argv[1]] + sys.argv[2:]
try:
    runpy.run_path(sys.argv[0], run_name="__main__")
    rc = 0
except SystemExit as e:
    rc = e.code
host = sorted({m.split(".")[0] for m in sys.modules} & {"filtercam", "usb", "numpy", "click"})
paths = [p for p in sys.path if p.rstrip("/").endswith("host/python")]
print("PROBE", rc, ",".join(host) or "-", ",".join(paths) or "-", file=sys.stderr)
"""


def probe(*args: str) -> tuple[subprocess.CompletedProcess[str], list[str]]:
    p = subprocess.run([sys.executable, "-S", "-c", PROBE, *args], capture_output=True, text=True, timeout=60)
    line = next(ln for ln in p.stderr.splitlines() if ln.startswith("PROBE "))
    return p, line.split()[1:]


def test_the_package_imports_the_standard_library_only() -> None:
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import fcfiles.atomic, fcfiles.dfuse_file, "
            "fcfiles.image_header, fcfiles.errors; print(sorted({m.split('.')[0] for m in sys.modules} - "
            "set(sys.stdlib_module_names) - {'fcfiles', '__main__'}))")
    p = subprocess.run([sys.executable, "-S", "-c", code, str(Path(fcfiles.__file__).parent.parent)],
                       capture_output=True, text=True, timeout=60, check=True)
    assert p.stdout.strip() == "[]"


def test_the_tools_run_without_the_host_package(tmp_path: Path) -> None:
    dfu = tmp_path / "fw.dfu"
    dfu.write_bytes(dfu_of(fixture_flat(version=0x030405)))
    p, (rc, host, paths) = probe(str(TOOLS / "fcimage.py"), "info", str(dfu))
    assert (rc, host, paths) == ("0", "-", "-"), p.stderr
    assert json.loads(p.stdout)["version"] == "3.4.5"
    p, (rc, host, paths) = probe(str(TOOLS / "fcdfuse.py"), "check", str(dfu))
    assert (rc, host, paths) == ("0", "-", "-"), p.stderr


def test_one_exception_hierarchy_across_the_layers() -> None:
    assert filtercam.errors.FiltercamError is errors.FiltercamError
    assert filtercam.errors.InputError is errors.InputError
    assert filtercam.firmware.errors.ImageError is errors.ImageError
    assert issubclass(errors.ImageError, filtercam.errors.InputError)
    assert issubclass(errors.DfuseError, filtercam.errors.InputError) and errors.DfuseError.exit_code == 2


def test_board_names_follow_the_generated_table() -> None:
    # fcfiles cannot import the generated table (it is the host package's); the ids it names must be the table's.
    assert set(image_header.BOARD_NAMES) == {int(BoardType.STM32F411_BLACKPILL), int(BoardType.SIMULATOR)}
    assert image_header.board_name(int(BoardType.STM32F411_BLACKPILL)) == "WeAct Black Pill STM32F411CE"
    assert image_header.board_name(7) == "unknown board 7"
