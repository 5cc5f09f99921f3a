# SPDX-License-Identifier: MIT
"""Anything that moves hardware stops when interrupted: the guard around every moving CLI command.

    with MotionGuard(g) as guard:          # SIGINT and SIGTERM now stop the gantry instead of killing the program
        g.move(...)                        # (or home, jog, a scan)

On Ctrl-C or SIGTERM inside the block, on a timeout (DeviceTimeoutError / a wait that ran out) or on any other
exception, the guard sends STOP — a controlled deceleration at the configured acceleration, positions kept — waits
until the axes are at rest, reads where they stopped and raises MotionStopped saying why and where. The command
therefore never exits with motion running unannounced. A second Ctrl-C while it waits for the rest sends ESTOP."""
from __future__ import annotations

import signal
import threading
import types
from typing import Any, Callable

from filtercam.errors import FiltercamError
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
    return ", ".join(f"{name} = {status.position_mm[a]:.3f} mm" for a, name in enumerate(axes)
                     if a < len(status.position_mm))


class MotionGuard:
    """Stops the gantry `g` (a filtercam.Gantry) when the block is left by a signal, a timeout or an error."""

    def __init__(self, g: Any, *, say: Callable[[str], None] | None = None) -> None:
        self.g = g
        self.say = say or (lambda _line: None)
        self._old: dict[int, Any] = {}
        self._hits = 0

    def _handler(self, signum: int, frame: types.FrameType | None) -> None:
        self._hits += 1
        if self._hits > 1:  # a second signal while stopping: the user insists
            self.g.estop()
            self.say("second interrupt: emergency stop sent (positions lost; `filtercam gantry clear`, then home)")
            return
        raise _Signalled(signum)

    def __enter__(self) -> "MotionGuard":
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def _restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def _stop_and_wait(self) -> Any:
        """STOP, then the status once at rest (or as it is after REST_TIMEOUT_S)."""
        try:
            self.g.stop()
        except FiltercamError as e:  # e.g. the state accepts no STOP (already faulted): report what there is
            self.say(f"STOP not accepted: {e}")
        self.g.wait_state({st.name for st in State} - MOVING, REST_TIMEOUT_S)
        return self.g.status()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: Any) -> bool:
        try:
            if exc is None:
                return False
            if isinstance(exc, MotionStopped):
                return False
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
                return False
            if st.state in MOVING:
                raise MotionStopped(f"{exc}; STOP sent but the controller is still {st.state}", 1, st) from exc
            self.say(f"stopped in state {st.state} at {position_text(st)}")
            return False
        finally:
            self._restore()
