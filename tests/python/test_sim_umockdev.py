# SPDX-License-Identifier: MIT
"""pyusb against the simulated controller presented as a real USB device by umockdev (sim/umockdev/run.py)."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent


def _umockdev_missing() -> str:
    """Why the umockdev path cannot run here ('' when it can): Debian's python3 with gi and UMockdev is needed."""
    if not Path("/usr/bin/python3").exists():
        return "/usr/bin/python3 missing"
    probe = subprocess.run(["/usr/bin/python3", "-c", "import gi; gi.require_version('UMockdev', '1.0'); "
                            "from gi.repository import UMockdev"], capture_output=True, text=True)
    return "" if probe.returncode == 0 else f"umockdev GI bindings missing: {probe.stderr.strip()[-200:]}"


def _harness() -> tuple[Path, Path]:
    """(run.py, filtercam-sim): the ones installed with the package (filtercam/_sim), else a build tree's."""
    spec = importlib.util.find_spec("filtercam")
    inst = Path(spec.origin).resolve().parent / "_sim" if spec and spec.origin else REPO / "missing"
    if (inst / "filtercam-sim").exists() and (inst / "umockdev" / "run.py").exists():
        return inst / "umockdev" / "run.py", inst / "filtercam-sim"
    built = sorted(REPO.glob("build/*/sim/filtercam-sim"), key=lambda p: p.stat().st_mtime)
    if built:
        return REPO / "sim" / "umockdev" / "run.py", built[-1]
    pytest.fail(f"filtercam-sim is neither installed in {inst} nor built under {REPO}/build")


@pytest.mark.skipif(bool(_umockdev_missing()), reason=_umockdev_missing() or "umockdev present")
def test_pyusb_reads_descriptors_and_identifies() -> None:
    run, daemon = _harness()
    proc = subprocess.run(["/usr/bin/python3", str(run), "--daemon", str(daemon),
                           "--", sys.executable, str(HERE / "sim_pyusb_child.py")],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["found"]
    assert r["product"] == "filtercam gantry controller"
    assert len(r["serial"]) == 24 and all(c in "0123456789ABCDEF" for c in r["serial"])
    assert r["bcdUSB"] == 0x0210
    assert r["interfaces"] == [[0, 0xFF, 0, 0], [1, 0xFE, 1, 1]]
    assert r["endpoints"] == [0x01, 0x81, 64]
    # DFU 1.1 functional descriptor: bitWillDetach | bitCanUpload | bitCanDnload, 1 s detach timeout.
    assert r["dfu"] == {"attributes": 0x0B, "detach_timeout_ms": 1000, "transfer_size": 2048, "version": 0x0110}
    ident = r["identify"]
    assert ident["proto_major"] == 1 and ident["axes"] == 3
    assert ident["uid"] == r["serial"]
    assert ident["board_type"] == 0xFFFE
