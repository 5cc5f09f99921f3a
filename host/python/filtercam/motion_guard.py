# SPDX-License-Identifier: MIT
"""Anything that moves hardware stops when interrupted: the guard around every moving CLI command.

    with MotionGuard(g) as guard:          # SIGINT and SIGTERM now stop the gantry instead of killing the program
        g.move(...)                        # (or home, jog, a scan)

On Ctrl-C or SIGTERM inside the block, on a timeout (DeviceTimeoutError / a wait that ran out) or on any other
exception, the guard sends STOP — a controlled deceleration at the configured acceleration, positions kept — waits
until the axes are at rest, reads where they stopped and raises MotionStopped saying why and where. The command
therefore never exits with motion running unannounced. A second Ctrl-C while it waits for the rest sends ESTOP.

The STOP itself does not wait for the main thread: Python runs a signal handler only when the blocking call it is
in returns (up to a wait slice later), so the guard also registers a wakeup fd (signal.set_wakeup_fd), whose byte
the C-level handler writes at once, and a watcher thread sends STOP (ESTOP on the second signal) the moment it
reads it; the library is thread-safe."""
from __future__ import annotations

import signal
import socket
import threading
import types
from typing import Any, Callable

from filtercam.errors import DeviceRejectedError, FiltercamError, InputError
from filtercam.protocol_table import State

REST_TIMEOUT_S = 30.0  # longest deceleration the guard waits for before it reports the state as it is
MOVING = {"MOVING", "HOMING"}


class MotionStopped(FiltercamError):
    """A moving command was stopped before it finished (signal, timeout or error); the message says where."""

    def __init__(self, message: str, exit_code: int, status: Any = None) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.status = status


class _Signalled(BaseException):
    """Raised in the main thread by the guard's signal handler (not an Exception: nothing swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def position_text(status: Any, axes: str = "xyz") -> str:
    """ "x = 12.345 mm, y = …" of a Status."""
    return ", ".join(f"{name} = {status.position_um[a] / 1000:.3f} mm" for a, name in enumerate(axes)
                     if a < len(status.position_um))


class MotionGuard:
    """Stops the gantry `g` (a filtercam.Gantry) when the block is left by a signal, a timeout or an error."""

    def __init__(self, g: Any, *, say: Callable[[str], None] | None = None) -> None:
        self.g = g
        self.say = say or (lambda _line: None)
        self._old: dict[int, Any] = {}
        self._hits = 0
        self._wake: tuple[socket.socket, socket.socket] | None = None
        self._old_fd = -1
        self._watcher: threading.Thread | None = None

    def _handler(self, signum: int, frame: types.FrameType | None) -> None:
        self._hits += 1
        if self._hits == 1:
            raise _Signalled(signum)

    def _watch(self, r: socket.socket) -> None:
        """Stop at once on the first signal, e-stop on the second (runs beside the main thread)."""
        seen = 0
        while True:
            try:
                data = r.recv(64)
            except OSError:
                return
            if not data:
                return
            for signum in data:
                if signum not in (signal.SIGINT, signal.SIGTERM):
                    continue
                seen += 1
                try:
                    if seen == 1:
                        self.g.stop()
                    else:
                        self.g.estop()
                        self.say("second interrupt: emergency stop sent (positions lost; `filtercam gantry clear`, "
                                 "then home)")
                except FiltercamError:
                    pass  # reported by the main thread's own stop

    def __enter__(self) -> "MotionGuard":
        if threading.current_thread() is threading.main_thread():
            r, w = socket.socketpair()
            w.setblocking(False)
            self._wake = (r, w)
            self._old_fd = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
            self._watcher = threading.Thread(target=self._watch, args=(r,), name="filtercam-motion-guard",
                                             daemon=True)
            self._watcher.start()
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def _restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()
        if self._wake is not None:
            signal.set_wakeup_fd(self._old_fd)
            r, w = self._wake
            w.close()
            r.shutdown(socket.SHUT_RDWR)
            if self._watcher is not None:
                self._watcher.join(5)
            r.close()
            self._wake = None

    def _stop_and_wait(self) -> Any:
        """STOP, then the status once at rest (or as it is after REST_TIMEOUT_S)."""
        try:
            self.g.stop()
        except FiltercamError as e:  # e.g. the state accepts no STOP (already faulted): report what there is
            self.say(f"STOP not accepted: {e}")
        self.g.wait_state({st.name for st in State} - MOVING, REST_TIMEOUT_S)
        return self.g.status()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: Any) -> None:
        try:
            if exc is None:
                return None
            if isinstance(exc, (MotionStopped, DeviceRejectedError, InputError)):
                return None  # refused before anything moved (the controller executed nothing)
            if isinstance(exc, _Signalled) or isinstance(exc, KeyboardInterrupt):
                signum = exc.signum if isinstance(exc, _Signalled) else signal.SIGINT
                name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
                st = self._stop_and_wait()
                raise MotionStopped(f"{name}: stopped (controlled deceleration) in state {st.state} at "
                                    f"{position_text(st)}", 128 + int(signum), st) from None
            try:
                st = self._stop_and_wait()
            except FiltercamError as stop_error:  # the link itself failed: the original error says why
                self.say(f"could not stop the gantry: {stop_error}")
                return None
            if st.state in MOVING:
                raise MotionStopped(f"{exc}; STOP sent but the controller is still {st.state}", 1, st) from exc
            self.say(f"stopped in state {st.state} at {position_text(st)}")
            return None
        finally:
            self._restore()
