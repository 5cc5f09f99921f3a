# SPDX-License-Identifier: MIT
"""Run a long call into the C library so that Ctrl-C is honoured at once.

A C call that released the GIL cannot be interrupted: Python runs its SIGINT handler only when the call returns,
seconds later. interruptible() runs the call on a daemon thread while the calling thread waits in short slices,
so KeyboardInterrupt reaches the caller within WAIT_S. The abandoned call finishes (or dies with the process) on
its own thread; its result is dropped. Use it only for pure computations (no files, no devices)."""
from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")
WAIT_S = 0.1


def interruptible(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """fn(*args, **kwargs), raising KeyboardInterrupt within WAIT_S of Ctrl-C (and fn's own exceptions)."""
    outcome: dict[str, Any] = {}

    def work() -> None:
        try:
            outcome["value"] = fn(*args, **kwargs)
        except BaseException as e:  # noqa: BLE001 - handed to the caller below
            outcome["error"] = e

    worker = threading.Thread(target=work, name="filtercam-compute", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(WAIT_S)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]  # type: ignore[no-any-return]
