# SPDX-License-Identifier: MIT
"""A head-row store for the Dask tests whose reading kills the worker process once, in the middle of a slab."""
from __future__ import annotations

import os
import signal
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from filtercam.optics.store import RawHeadRows


@dataclass(frozen=True)
class KillOnce(RawHeadRows):
    """Reading head row `kill_at` the first time (no `marker` file yet) SIGKILLs the reading process."""

    kill_at: int = 0
    marker: str = ""

    def read(self, m: int, columns: tuple[int, int] | None = None
             ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]:
        if m == self.kill_at and self.marker:
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os.kill(os.getpid(), signal.SIGKILL)
        return super().read(m, columns)
