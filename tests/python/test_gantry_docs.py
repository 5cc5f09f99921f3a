# SPDX-License-Identifier: MIT
"""docs/gantry.md's examples, run as written against a private simulator daemon: every `filtercam gantry` line of
section 4 in order (the CLI finds the daemon by itself, as the document says), then the Python program of section 5."""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from gantry_support import daemon

DOC = Path(__file__).resolve().parents[2] / "docs" / "gantry.md"
ENTRY = Path(sys.executable).with_name("filtercam")


def section(text: str, number: int) -> str:
    start = text.index(f"\n## {number}.")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def shell_lines(text: str) -> list[str]:
    """The `filtercam gantry` commands of the ```sh blocks, comments removed."""
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            cmd = line.split("#", 1)[0].strip()
            if cmd.startswith("filtercam gantry"):
                lines.append(cmd)
    return lines


@pytest.mark.skipif(not ENTRY.exists(), reason=f"no installed entry point at {ENTRY}")
def test_section_4_commands_and_section_5_program(tmp_path: Path) -> None:
    text = DOC.read_text(encoding="utf-8")
    commands = shell_lines(section(text, 4))
    assert len(commands) >= 19 and any("axis configure" in c for c in commands)
    with daemon(tmp_path) as (sock, _sim):
        env = {**os.environ, "FILTERCAM_SIM_SOCKET": sock, "FILTERCAM_CONFIG": str(tmp_path / "none.toml"),
               "PYTHONWARNINGS": "ignore"}
        env.pop("FILTERCAM_TRANSPORT", None)
        for cmd in commands:
            argv = shlex.split(cmd)
            run = subprocess.run([str(ENTRY), *argv[1:]], capture_output=True, text=True, env=env, timeout=120)
            assert run.returncode == 0, f"{cmd}\n{run.stderr}"
            assert "Traceback" not in run.stderr
        program = re.search(r"```python\n(.*?)```", section(text, 5), re.S)
        assert program
        code = program.group(1).replace("socket:/run/user/1000/filtercam-sim.sock", f"socket:{sock}")
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert run.returncode == 0, run.stderr
        assert run.stdout.startswith("IDLE [2. 2. 2. 0.]"), run.stdout
        assert "BAD_STATE" in run.stdout or "ESTOP" in run.stdout
