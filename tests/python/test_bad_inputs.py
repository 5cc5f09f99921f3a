# SPDX-License-Identifier: MIT
"""The bad-input corpus (bad_inputs.toml): every entry exits with its code and message, without a traceback and
without leaving any file but its inputs — run through the installed `filtercam` entry point, as a user would."""
from __future__ import annotations

import os
import resource
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

CORPUS = Path(__file__).with_name("bad_inputs.toml")
ENTRY = Path(os.environ.get("FILTERCAM_ENTRY", Path(sys.executable).with_name("filtercam")))
CASES: list[dict[str, Any]] = tomllib.loads(CORPUS.read_text(encoding="utf-8"))["case"]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() if p.is_file() else b"<dir>" for p in sorted(root.rglob("*"))}


def _limit(mb: int | None) -> Any:
    if mb is None:
        return None

    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (mb << 20, resource.RLIM_INFINITY))
    return apply


@pytest.mark.skipif(not ENTRY.exists(), reason=f"no installed entry point at {ENTRY}")
@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_bad_input(case: dict[str, Any], tmp_path: Path) -> None:
    work = tmp_path / "work"
    work.mkdir()
    for rel, content in case.get("files", {}).items():
        path = work / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(bytes.fromhex(content[4:]) if content.startswith("hex:") else content.encode())
    before = _tree(tmp_path)
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "FILTERCAM_CONFIG": str(tmp_path / "no-config.toml")}
    env.pop("FILTERCAM_TRANSPORT", None)
    env.update({k: str(work / v) if k in ("FILTERCAM_CONFIG", "FILTERCAM_SIM_SOCKET") else v
                for k, v in case.get("env", {}).items()})
    run = subprocess.run([str(ENTRY), *case["argv"]], cwd=work, capture_output=True, text=True, timeout=120,
                         env=env, preexec_fn=_limit(case.get("rlimit_as_mb")))
    assert "Traceback" not in run.stderr, run.stderr
    assert run.returncode == case["exit"], (run.returncode, run.stderr)
    assert case["message"] in run.stderr, run.stderr
    assert _tree(tmp_path) == before, "files left behind or changed"  # nothing written, no temporary file
