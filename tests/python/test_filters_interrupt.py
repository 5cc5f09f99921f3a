# SPDX-License-Identifier: MIT
"""`filtercam filters design` on a large film: every phase longer than a second shows its progress, and Ctrl-C
(SIGINT) ends the command promptly with exit code 130 and no file, neither the output folder nor a temporary one."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from interrupt_support import interrupt_at

pytestmark = pytest.mark.integration

# bell, support 4 h, h = 10 mm at 4000 dpi: a 6300 × 6300 film, tens of seconds of work in several phases
LARGE = ["filters", "design", "--basis", "bell", "--dual", "compact", "--support", "4", "--spacing-mm", "10",
         "--dpi", "4000"]
PROMPT_S = 1.0  # from SIGINT to the exit: the work stops at the next block of rows


@pytest.mark.parametrize("phase", ["filter", "split posneg", "encode positive"])
def test_ctrl_c_in_a_long_phase_stops_at_once_and_leaves_nothing(tmp_path: Path, phase: str) -> None:
    out = tmp_path / "masks"
    proc = subprocess.Popen([sys.executable, "-c", "from filtercam.cli import main; main()", *LARGE, "--out",
                             str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    rc, stopped_s, err = interrupt_at(proc, phase.encode())  # its progress bar shows: the phase lasts > 1 s
    assert rc == 130, err
    assert stopped_s < PROMPT_S, f"exit {stopped_s:.2f} s after SIGINT"
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == [], "an interrupted design left files behind"
