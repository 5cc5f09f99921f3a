# SPDX-License-Identifier: MIT
"""Inside the VM: a long move over libusb stopped three ways (issue 9). One process (`filtercam gantry move`) holds
the controller on the raw_gadget stack and drives a long move; it is stopped by Ctrl-C (SIGINT to it: its guard
sends STOP), then by a second process (`filtercam gantry stop`, then `estop`), which cannot claim the interface and
reaches the controller through the EP0 safety channel (PROTOCOL.md 1.2). A sampler on a third safety channel records
(state, x, device time) throughout, so the checks use the device's own clock: Ctrl-C and STOP bring the head to rest
within the deceleration distance v^2/2a of where it stopped cruising, ESTOP holds it where it was at once, and the
mover reports the position the controller has."""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

from filtercam.errors import DeviceTimeoutError, UnsupportedError
from filtercam.gantry import Gantry, SafetyChannel

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from gantry_support import configure  # noqa: E402  (the simulator's default mechanics)

# x moves at 1 mm/s, so a move across the travel lasts minutes: a CLI process takes from seconds to well over a
# minute to start under the VM's emulation (the more the host is loaded), and the second client must find the first
# one still moving; the test lasts only as long as the processes take to start. configure()'s acceleration.
V, A = 1.0, 500.0
BRAKE_MM = V * V / (2 * A)   # 1 µm: the bound is one sample interval and one step
ENTRY = Path(sys.executable).with_name("filtercam")
Sample = tuple[str, float, int]  # state, x in mm, device microseconds


class Sampler:
    """The controller's status every 500 ms, through its own safety channel (each read is a control transfer:
    more would crowd the emulated EP0)."""

    def __init__(self, ch: SafetyChannel) -> None:
        self.samples: list[Sample] = []
        # Status reads the loaded guest did not answer within the channel's 1 s, and the request after such a late
        # one, which the kernel stalls while raw_gadget still holds the late one (docs/vm-tests.md): samples missed.
        self.missed = 0
        self._ch = ch  # opened once for the whole run: an open reads the serial, which a late request can stall
        self._done = threading.Event()
        self._t = threading.Thread(target=self._run)

    def _run(self) -> None:
        while not self._done.is_set():
            try:
                st = self._ch.status()
            except (DeviceTimeoutError, UnsupportedError):
                self.missed += 1
                continue
            self.samples.append((st.state, float(st.position_mm[0]), int(st.device_us)))
            time.sleep(0.5)

    def settle(self, n: int = 3) -> int:
        """Wait for n more samples; returns the index of the first of them."""
        first, deadline = len(self.samples), time.monotonic() + 60
        while len(self.samples) < first + n:
            assert time.monotonic() < deadline, "the sampler stopped sampling"
            time.sleep(0.05)
        return first

    def __enter__(self) -> "Sampler":
        self._t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()
        self._t.join()


def cli(serial: str, *args: str) -> list[str]:
    return [str(ENTRY), "gantry", "--device", serial, *args]


def cruising(ch: SafetyChannel, start: float) -> float:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            st = ch.status()
        except (DeviceTimeoutError, UnsupportedError):  # the loaded guest answered late (see Sampler): ask again
            continue
        if st.state == "MOVING" and abs(float(st.position_mm[0]) - start) > 3:
            return float(st.position_mm[0])
        time.sleep(0.5)
    raise AssertionError("the move never got going")


STEP_MM = 1 / 80  # configure(): 80 steps/mm


def speed(samples: list[Sample], i: int) -> float:
    """mm/s over the 10 ms (device time) up to sample i, so that one step's quantization is small against it."""
    j = i - 1
    while j > 0 and samples[i][2] - samples[j][2] < 10_000:
        j -= 1
    return abs(samples[i][1] - samples[j][1]) / max(samples[i][2] - samples[j][2], 1) * 1e6


def second_client(serial: str, verb: str) -> subprocess.CompletedProcess[str]:
    t0 = time.monotonic()
    r = subprocess.run(cli(serial, verb), capture_output=True, text=True, timeout=120)
    print(f"--- filtercam gantry {verb} (exit {r.returncode}, {time.monotonic() - t0:.1f} s):\n{r.stdout}{r.stderr}",
          flush=True)
    assert r.returncode == 0, r.stderr
    assert "held by another program: sent through the safety channel" in r.stderr, r.stderr
    return r


def against_a_mover(ch: SafetyChannel, sampler_ch: SafetyChannel, serial: str, target: float,
                    act: Callable[[subprocess.Popen[str], Sampler], object]) -> tuple[Sampler, int, str, str, int]:
    """A `filtercam gantry move` to `target` holds the controller; once it cruises, `act` stops it (a second
    client, or a signal to the mover). Returns the samples, the mover's exit status and output, and the index of
    the first sample taken after the mover ended."""
    start = float(ch.status().position_mm[0])
    mover = subprocess.Popen(cli(serial, "move", "-x", str(target), "--speed", str(V)), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    cruising(ch, start)
    with Sampler(sampler_ch) as s:
        act(mover, s)
        out, err = mover.communicate(timeout=120)
        settled = s.settle()
    print(f"--- mover (exit {mover.returncode}):\n{out}{err}", flush=True)
    return s, mover.returncode, out, err, settled


def controlled_stop(ch: SafetyChannel, s: Sampler, settled: int, what: str) -> float:
    """The head came to rest, homed, within v^2/2a of the last sample still at speed (plus one sample interval at
    full speed, as the stop may have come anywhere in it, and one step); returns the rest position."""
    st = ch.status()
    rest = float(st.position_mm[0])
    assert st.state == "IDLE" and st.homed[0], st
    cruise = [i for i in range(1, len(s.samples)) if speed(s.samples, i) > 0.8 * V]
    assert cruise and cruise[-1] + 1 < len(s.samples), "no sample at speed followed by one slower"
    last = s.samples[cruise[-1]]
    gap_mm = V * (s.samples[cruise[-1] + 1][2] - last[2]) * 1e-6
    travelled = abs(rest - last[1])
    print(f"{what}: cruising at x = {last[1]:.3f} mm, rest at {rest:.3f} mm: {travelled:.3f} mm "
          f"(v^2/2a = {BRAKE_MM} mm, sample gap {gap_mm:.3f} mm), {len(s.samples)} samples, "
          f"{s.missed} status reads missed", flush=True)
    assert travelled <= BRAKE_MM + gap_mm + STEP_MM, travelled
    assert all(x == rest for _state, x, _us in s.samples[settled:]), "not at rest after the mover ended"
    return rest


def ctrl_c(mover: subprocess.Popen[str], s: Sampler) -> None:
    """SIGINT to the mover once the sampler has seen it at speed (a second client needs seconds to start; this
    comes at once)."""
    s.settle()
    mover.send_signal(signal.SIGINT)


def far_end(x: float) -> float:
    return 10.0 if x > 150 else 290.0


def main() -> int:
    serial = sys.argv[1]
    with Gantry.open(serial, "usb") as g:
        configure(g)
        g.home(timeout=120)
    with SafetyChannel.open("usb", serial) as ch, SafetyChannel.open("usb", serial) as sampler_ch:
        # Ctrl-C to the mover: its guard sends STOP (controlled deceleration, positions kept) and reports where
        s, rc, out, err, settled = against_a_mover(ch, sampler_ch, serial, 290.0, ctrl_c)
        rest = controlled_stop(ch, s, settled, "Ctrl-C")
        m = re.search(r"Ctrl-C: stopped \(controlled deceleration\) in state IDLE at x = ([-0-9.]+) mm", err)
        assert rc == 130 and m and abs(float(m.group(1)) - rest) < 1e-3 and "Traceback" not in err, \
            "the mover did not report the rest position"

        # STOP from the second client: the same deceleration; the mover says it was stopped short of its target
        s, rc, out, err, settled = against_a_mover(ch, sampler_ch, serial, far_end(rest),
                                                   lambda _m, _s: second_client(serial, "stop"))
        rest = controlled_stop(ch, s, settled, "STOP")
        m = re.search(r"stopped before its target .* at rest at x = ([-0-9.]+) mm", err)  # the mover's own report
        assert rc == 3 and m and abs(float(m.group(1)) - rest) < 1e-3, "the mover did not report the rest position"

        # ESTOP from the second client: the head holds where it was, the mover sees the fault
        estop: list[subprocess.CompletedProcess[str]] = []
        s, rc, out, err, settled = against_a_mover(ch, sampler_ch, serial, far_end(rest),
                                                   lambda _m, _s: estop.append(second_client(serial, "estop")))
        assert "state ESTOP" in estop[0].stdout, estop[0].stdout
        assert rc == 3 and "ESTOP" in err and "Traceback" not in err, err
        first = next(i for i, (state, _x, _us) in enumerate(s.samples) if state == "ESTOP")
        before, at = s.samples[first - 1], s.samples[first]
        assert before[0] == "MOVING", before
        gap_mm = V * (at[2] - before[2]) * 1e-6
        held = {x for _state, x, _us in s.samples[first:]}
        print(f"ESTOP: moving at x = {before[1]:.3f} mm, held at {at[1]:.3f} mm (sample gap {gap_mm:.3f} mm), "
              f"{s.missed} status reads missed", flush=True)
        assert abs(at[1] - before[1]) <= gap_mm + 1e-3 and len(held) == 1, (before, at, held)
        m = re.search(r"stopped in state ESTOP at x = ([-0-9.]+) mm", err)
        assert m and abs(float(m.group(1)) - at[1]) < 1e-3, err
    print("usb-safety: Ctrl-C to the mover, STOP and ESTOP from a second client over libusb: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
