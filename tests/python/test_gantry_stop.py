# SPDX-License-Identifier: MIT
"""Stopping a long move, per transport (issue 9): Ctrl-C of the program that drives it, and ESTOP/STOP from a second
client through the safety channel (PROTOCOL.md 1.2). The simulator runs in real time, so positions are those of a
real gantry: the head must come to rest within the deceleration distance v²/2a (plus what it covers while the stop
request travels) of where it was when the stop was asked for, and the command must report that position.

In-process: a Gantry on "sim:realtime", SIGINT delivered to this process under MotionGuard, the second client on the
same simulator. Daemon: `filtercam-sim --realtime`, the CLI in a subprocess, the second client another process'
SafetyChannel. USB (libusb through umockdev): tests/host/device/test_gantry_paths.c `usb` (host.gantry.usb)."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from gantry_support import configure, daemon

from filtercam.errors import DeviceFaultError
from filtercam.gantry import Gantry, SafetyChannel
from filtercam.motion_guard import MotionGuard, MotionStopped

V, A = 50.0, 500.0                  # configure(): mm/s, mm/s^2
BRAKE_MM = V * V / (2 * A)          # 2.5 mm
LATENCY_MM = V * 0.05               # 50 ms for the stop to reach the controller on a loaded test machine
ENTRY = Path(sys.executable).with_name("filtercam")


def cruising(status: callable, start_mm: float) -> float:  # type: ignore[valid-type]
    """Wait (real time) until the head cruises at least 20 mm from `start_mm`; its x then."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        st = status()
        if st.state == "MOVING" and abs(st.position_mm[0] - start_mm) > 20:
            return float(st.position_mm[0])
        time.sleep(0.01)
    pytest.fail("the move never got going")


def test_in_process_ctrl_c_and_second_client() -> None:
    with Gantry.open(transport="sim:realtime") as g:
        configure(g)
        g.home(timeout=60)
        safety = g.safety()
        # Ctrl-C: SIGINT to this process while the main thread waits in g.move under the guard
        start = float(g.status().position_mm[0])
        at_signal: list[float] = []

        def interrupt() -> None:
            at_signal.append(cruising(safety.status, start))
            os.kill(os.getpid(), signal.SIGINT)

        t = threading.Thread(target=interrupt)
        t.start()
        with pytest.raises(MotionStopped, match=r"Ctrl-C: stopped \(controlled deceleration\) in state IDLE at x = "
                           ) as stopped:
            with MotionGuard(g):
                g.move({0: 290.0}, timeout=60)
        t.join()
        end = float(stopped.value.status.position_mm[0])
        assert stopped.value.exit_code == 130
        assert 0 <= end - at_signal[0] <= BRAKE_MM + LATENCY_MM
        assert g.status().homed[0]  # a controlled stop keeps the positions
        # a second client's ESTOP: the move is aborted where the head was, the session sees the fault
        start = end

        def estop() -> None:
            at_signal.append(cruising(safety.status, start))
            safety.estop()

        t = threading.Thread(target=estop)
        t.start()
        with pytest.raises(DeviceFaultError):
            g.move({0: 290.0}, timeout=60)
        t.join()
        st = safety.status()
        assert st.state == "ESTOP" and abs(float(st.position_mm[0]) - at_signal[1]) <= LATENCY_MM


def _cli(sock: str, *args: str) -> list[str]:
    return [str(ENTRY), "gantry", f"--transport=socket:{sock}", *args]


@pytest.mark.skipif(not ENTRY.exists(), reason=f"no installed entry point at {ENTRY}")
def test_daemon_ctrl_c_sigterm_and_second_client(tmp_path: Path) -> None:
    with daemon(tmp_path, "--realtime") as (sock, _client):
        with Gantry.open(transport=f"socket:{sock}") as g:
            configure(g)
            g.home(timeout=60)
        with SafetyChannel.open(f"socket:{sock}") as safety:
            for sig, code, word in ((signal.SIGINT, 130, "Ctrl-C"), (signal.SIGTERM, 143, "SIGTERM")):
                start = float(safety.status().position_mm[0])
                target = 290.0 if start < 150 else 10.0
                mover = subprocess.Popen(_cli(sock, "--watchdog-ms", "1000", "move", "-x", str(target)),
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                at = cruising(safety.status, start)
                assert safety.status().watchdog_ms == 1000  # a moving session arms the watchdog ...
                mover.send_signal(sig)
                out, err = mover.communicate(timeout=30)
                assert mover.returncode == code, err
                assert "Traceback" not in err
                m = re.search(rf"{word}: stopped \(controlled deceleration\) in state IDLE at x = ([-0-9.]+) mm", err)
                assert m, err
                end = float(m.group(1))
                assert end == pytest.approx(float(safety.status().position_mm[0]), abs=0.001)  # what it says is true
                assert 0 <= (end - at) * (1 if target > start else -1) <= BRAKE_MM + LATENCY_MM
                assert safety.status().watchdog_ms == 0  # ... and disarms it when it ends
            # the second terminal's STOP while the first CLI holds the controller: the mover says it was stopped short
            start = float(safety.status().position_mm[0])
            mover = subprocess.Popen(_cli(sock, "move", "-x", str(290.0 if start < 150 else 10.0)),
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            cruising(safety.status, start)
            second = subprocess.run(_cli(sock, "stop"), capture_output=True, text=True, timeout=30)
            assert second.returncode == 0, second.stderr
            out, err = mover.communicate(timeout=30)
            assert mover.returncode == 3 and "Traceback" not in err and "reached" not in out, (out, err)
            m = re.search(r"stopped before its target .* at rest at x = ([-0-9.]+) mm", err)
            assert m and float(m.group(1)) == pytest.approx(float(safety.status().position_mm[0]), abs=0.001), err
            # the second terminal's ESTOP while the first CLI holds the controller
            start = float(safety.status().position_mm[0])
            mover = subprocess.Popen(_cli(sock, "move", "-x", str(290.0 if start < 150 else 10.0)),
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            cruising(safety.status, start)
            samples: list[tuple[str, float]] = []  # (state, x) every few ms while the second terminal acts
            done = threading.Event()

            def sample() -> None:
                while not done.is_set():
                    st = safety.status()
                    samples.append((st.state, float(st.position_mm[0])))
                    time.sleep(0.005)

            sampler = threading.Thread(target=sample)
            sampler.start()
            second = subprocess.run(_cli(sock, "estop"), capture_output=True, text=True, timeout=30)
            time.sleep(0.2)
            done.set()
            sampler.join()
            assert second.returncode == 0, second.stderr
            assert "safety channel" in second.stderr and "state ESTOP" in second.stdout
            out, err = mover.communicate(timeout=30)
            assert mover.returncode == 3 and "ESTOP" in err and "Traceback" not in err, err
            first = next(i for i, (state, _x) in enumerate(samples) if state == "ESTOP")
            assert samples[first - 1][0] == "MOVING"  # it was moving right up to the e-stop ...
            assert abs(samples[-1][1] - samples[first - 1][1]) <= LATENCY_MM  # ... and stopped there at once
            assert len({x for state, x in samples[first:]}) == 1
            assert "stopped in state ESTOP at x = " in err  # the mover reports where the head is
