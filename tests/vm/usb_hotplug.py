# SPDX-License-Identifier: MIT
"""Inside the VM: the host library's libusb transport through hotplug. A move runs; the gadget's cable is pulled
(SIGUSR1 to filtercam-sim-gadget) and put back; the session sees the removal and the arrival, reconnects by serial,
and the move the firmware kept running ends where it was sent."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from filtercam.gantry import Gantry

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from gantry_support import configure  # noqa: E402  (the simulator's default mechanics)


def wait_event(g: Gantry, kind: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ev = g.next_event(timeout=end - time.monotonic())
        if ev is not None:
            print(f"event: {ev.kind} {ev.name}")
            if ev.kind == kind:
                return
    raise AssertionError(f"no '{kind}' event within {timeout} s")


def lsusb_has_device() -> bool:
    return subprocess.run(["lsusb", "-d", "1209:0001"], capture_output=True).returncode == 0


def main() -> int:
    serial, gadget_pid = sys.argv[1], int(sys.argv[2])
    with Gantry.open(serial, "usb") as g:
        configure(g)
        st = g.home()
        print("homed:", st.state, st.position_mm)
        g.move({0: 180.0}, wait=False, max_velocity_mm_s=20.0)
        os.kill(gadget_pid, signal.SIGUSR1)  # cable out
        wait_event(g, "disconnected", 30)
        assert not lsusb_has_device(), "the kernel still lists the device after removal"
        os.kill(gadget_pid, signal.SIGUSR1)  # cable in
        wait_event(g, "reconnected", 60)
        assert g.serial == serial
        end = time.monotonic() + 60
        while True:
            st = g.status()
            pos = float(st.position_mm[0])
            if not any(st.moving) and abs(pos - 180.0) < 1e-3:
                break
            assert time.monotonic() < end, f"move did not end at 180 mm: {st.state} {pos}"
            time.sleep(0.2)
        print(f"hotplug: removal and arrival seen, reconnected by serial, move ended at {pos} mm; "
              f"stats {g.stats()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
