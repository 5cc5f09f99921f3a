# SPDX-License-Identifier: MIT
"""Ctrl-C a command at a chosen moment: wait until its stderr shows a phrase (a progress bar naming the phase),
send SIGINT, and measure how long it takes to exit. stderr is read on a thread the whole time, so the child can
never block on a full pipe."""
from __future__ import annotations

import signal
import subprocess
import threading
import time


def interrupt_at(proc: subprocess.Popen[bytes], phrase: bytes, wait_s: float = 120.0) -> tuple[int, float, str]:
    """SIGINT `proc` (started with stderr=PIPE) once `phrase` appears on its stderr; returns (exit code, seconds from
    the signal to the exit, stderr). Fails if the phrase does not appear within `wait_s`."""
    assert proc.stderr is not None
    stream = proc.stderr
    seen, err = threading.Event(), bytearray()

    def read() -> None:
        while chunk := stream.read1(4096):  # a BufferedReader: whatever has arrived, without waiting for more
            err.extend(chunk)
            if phrase in err:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert seen.wait(wait_s), err.decode(errors="replace")
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
        stopped_s = time.monotonic() - t0
    finally:
        proc.kill()
        proc.wait()
    reader.join(5)
    return rc, stopped_s, err.decode(errors="replace")
