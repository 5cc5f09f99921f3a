# SPDX-License-Identifier: MIT
"""Firmware in the loop: the cross-compiled core (fc-qemu-fil.elf, the port's startup, clocks, timers and HAL glue)
on QEMU's netduinoplus2 (STM32F405, -icount: deterministic device time), driven by the host library through the
uart: transport — the protocol conformance scenarios over the real target code.

Needs qemu-system-arm and the firmware build (cmake --preset firmware && cmake --build --preset firmware);
skipped otherwise. The image's location: $FILTERCAM_FW_BUILD (default build/firmware).
"""
from __future__ import annotations

import os
import random
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

from filtercam.errors import DeviceTimeoutError, FiltercamError, NoDeviceError
from filtercam.gantry import Gantry

REPO = Path(__file__).resolve().parents[2]
ELF = Path(os.environ.get("FILTERCAM_FW_BUILD", REPO / "build" / "firmware")) / \
    "firmware/ports/stm32f411/fc-qemu-fil.elf"
QEMU = shutil.which("qemu-system-arm")

pytestmark = pytest.mark.skipif(QEMU is None or not ELF.exists(),
                                reason="needs qemu-system-arm and the firmware build (fc-qemu-fil.elf)")


def wait_for_socket(path: Path, proc: subprocess.Popen[bytes], timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, "QEMU exited before creating its serial socket"
        assert time.monotonic() < end, "QEMU did not create its serial socket"
        time.sleep(0.01)


@pytest.fixture
def board(tmp_path: Path) -> Iterator[Path]:
    """A booted QEMU board; yields the Unix socket of its USART1 (the protocol link)."""
    sock = tmp_path / "usart1.sock"
    proc = subprocess.Popen(
        [str(QEMU), "-M", "netduinoplus2", "-display", "none", "-monitor", "none", "-nodefaults",
         # Time is the instruction count (deterministic), 1 ns per instruction: QEMU's model clocks the timers
         # faster than the HSI the firmware falls back to, so the device clock runs ahead of wall time by a
         # small factor; the host's heartbeat (100 ms) keeps well inside the device watchdog.
         "-icount", "shift=0,sleep=off",
         "-chardev", f"socket,id=link,path={sock},server=on,wait=off", "-serial", "chardev:link",
         "-kernel", str(ELF)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for_socket(sock, proc)
        yield sock
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def open_board(sock: Path, boot_s: float = 20.0) -> Gantry:
    """A session over the uart: transport. QEMU listens before the firmware has switched USART1 on (bytes sent
    earlier are lost, as on a real UART), so the first session may find no answer: retry until boot_s."""
    end = time.monotonic() + boot_s
    while True:
        try:
            return Gantry.open(None, f"uart:{sock}", heartbeat_ms=100)
        except (NoDeviceError, DeviceTimeoutError):
            if time.monotonic() > end:
                raise


def configure(g: Gantry) -> None:
    """Mechanics without limit switches (the emulated board has none): HOME sets the position."""
    for a in range(int(g.identity()["axis_count"])):
        # Slow enough for the polled step compare of the image (see fil_main.c) at emulation speed.
        g.configure_axis(a, steps_per_mm=80, travel_mm=(0, 300), max_velocity_mm_s=5, max_accel_mm_s2=50,
                         home_fast_mm_s=20, home_slow_mm_s=2, settle_us=1000, flags=0)


def next_named(g: Gantry, name: str, timeout: float) -> dict[str, object]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ev = g.next_event(timeout=end - time.monotonic())
        if ev is not None and ev.name == name:
            return dict(ev.fields, device_us=ev.device_us)
    raise AssertionError(f"no {name} event within {timeout} s")


def test_identify(board: Path) -> None:
    with open_board(board) as g:
        ident = g.identity()
        assert ident["axis_count"] == 4  # PINS_AXES of the port
        assert ident["board_uid"] == [0x51454D55, 0, 1]  # the image's fixed uid ("QEMU", 1)
        assert "SIMULATED" not in g.capabilities() and "DFU_DETACH" not in g.capabilities()
        t0 = g.clock_query()
        t1 = g.clock_query()
        assert t1 > t0  # TIM5 microsecond clock of the port runs


def test_config(board: Path) -> None:
    with open_board(board) as g:
        mark = g.config_read("QUEUE_LOW_MARK")
        assert g.config_write("QUEUE_LOW_MARK", mark + 1) == mark + 1
        assert g.config_read("QUEUE_LOW_MARK") == mark + 1
        with pytest.raises(FiltercamError):
            g.config_write("QUEUE_LOW_MARK", 1_000_000)  # out of range: refused, value unchanged
        assert g.config_read("QUEUE_LOW_MARK") == mark + 1


def test_moves(board: Path) -> None:
    with open_board(board) as g:
        configure(g)
        st = g.home()
        assert all(st.homed) and st.state == "IDLE"
        for target in (5.0, 1.25, 8.0):
            done = g.move({0: target, 1: target / 2}, timeout=60)
            assert done["result"] == 0
            st = g.status()
            assert abs(float(st.position_mm[0]) - target) < 1 / 80
            assert abs(float(st.position_mm[1]) - target / 2) < 1 / 80
        with pytest.raises(FiltercamError):
            g.move({0: 400.0})  # out of travel


def test_trigger(board: Path) -> None:
    with open_board(board) as g:
        g.trigger(width_us=5000, count=3, interval_us=20000)
        t = [int(next_named(g, "TRIGGER_FIRED", 30)["time_us"]) for _ in range(3)]  # type: ignore[call-overload]
        # Timed by the step timer compare, which this image polls from the main loop (fil_main.c): late by at
        # most one main-loop pass, never early by more than that pass.
        assert all(abs(b - a - 20000) <= 500 for a, b in zip(t, t[1:])), t


def test_watchdog(board: Path) -> None:
    with open_board(board) as g:
        configure(g)
        g.home()
        g.set_heartbeat(0)  # the host stops feeding it
        g.heartbeat(300)
        g.move({0: 290.0}, wait=False)
        next_named(g, "WATCHDOG_EXPIRED", 60)
        st = g.status()
        assert st.state == "FAULT" and st.fault == "WATCHDOG"
        end = time.monotonic() + 30
        while any(st.moving):  # decelerating to rest
            assert time.monotonic() < end, "the axis did not come to rest after the watchdog expired"
            time.sleep(0.05)
            st = g.status()
        assert float(st.position_mm[0]) < 290.0


class LossyRelay:
    """Relays between the transport (a Unix socket it listens on) and QEMU's serial socket, dropping or corrupting
    whole protocol frames (sync FC 5A, len, ~len, id, seq, payload, CRC-32: len + 11 bytes) with a seeded
    generator, in both directions — the UART delivers byte by byte, so a per-chunk fault would be a per-byte one."""

    SYNC = b"\xfc\x5a"

    def __init__(self, listen: Path, target: Path, seed: int, p_drop: float, p_flip: float) -> None:
        self.rng = random.Random(seed)
        self.p_drop, self.p_flip = p_drop, p_flip
        self.frames = self.dropped = self.flipped = 0
        self.lock = threading.Lock()
        self.server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.server.bind(str(listen))
        self.server.listen(1)
        self.target = target
        threading.Thread(target=self._accept, daemon=True).start()

    def _mangle(self, frame: bytes) -> bytes:
        with self.lock:
            self.frames += 1
            r = self.rng.random()
            if r < self.p_drop:
                self.dropped += 1
                return b""
            if r < self.p_drop + self.p_flip:
                self.flipped += 1
                i = self.rng.randrange(len(frame))
                return frame[:i] + bytes([frame[i] ^ (1 << self.rng.randrange(8))]) + frame[i + 1:]
        return frame

    def _pump(self, src: socket.socket, dst: socket.socket) -> None:
        buf = b""
        try:
            while data := src.recv(256):
                buf += data
                while True:
                    at = buf.find(self.SYNC)
                    if at < 0:  # no frame start: pass on all but a possible first sync byte
                        keep = 1 if buf.endswith(self.SYNC[:1]) else 0
                        dst.sendall(buf[:len(buf) - keep])
                        buf = buf[len(buf) - keep:]
                        break
                    if at > 0:
                        dst.sendall(buf[:at])
                        buf = buf[at:]
                    if len(buf) < 3 or len(buf) < buf[2] + 11:
                        break  # wait for the whole frame
                    n = buf[2] + 11
                    dst.sendall(self._mangle(buf[:n]))
                    buf = buf[n:]
        except OSError:
            pass

    def _accept(self) -> None:
        client, _ = self.server.accept()
        upstream = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        upstream.connect(str(self.target))
        threading.Thread(target=self._pump, args=(client, upstream), daemon=True).start()
        self._pump(upstream, client)


def test_lossy_link(board: Path, tmp_path: Path) -> None:
    relay = LossyRelay(tmp_path / "lossy.sock", board, seed=7, p_drop=0.05, p_flip=0.01)
    with open_board(tmp_path / "lossy.sock") as g:
        configure(g)
        for i in range(100):
            assert g.config_write("QUEUE_LOW_MARK", 1 + i % 4) == 1 + i % 4
        g.home()
        g.move({0: 3.0}, timeout=60)
        assert abs(float(g.status().position_mm[0]) - 3.0) < 1 / 80
        stats = g.stats()
    assert relay.dropped + relay.flipped > 0
    assert stats["retransmissions"] > 0, stats
