# SPDX-License-Identifier: MIT
"""CLI of the optics tools: `filtercam theory figure3`, `filtercam plan`, `filtercam filters design` — through click's
CliRunner and as subprocesses of the installed `filtercam` entry point."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from filtercam.cli.filters import filters
from filtercam.cli.plan import plan
from filtercam.cli.theory import theory
from filtercam.errors import InputError
from filtercam.optics import planner_io

# the installed entry point next to the interpreter (override with FILTERCAM_ENTRY to test another installation)
ENTRY = Path(os.environ.get("FILTERCAM_ENTRY", Path(sys.executable).with_name("filtercam")))
PLAN_ARGS = ["--sensor", "640x480", "--pitch-um", "5", "--basis", "bell", "--support", "4", "--spacing", "4",
             "--distance", "20", "--source-size", "30x10", "--source-distance", "50", "--exposures", "100,1000"]


def run_entry(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ENTRY), *args], capture_output=True, text=True, timeout=300)


@pytest.mark.integration  # a whole command or a long sweep
def test_theory_figure3(tmp_path: Path) -> None:
    res = CliRunner().invoke(theory, ["figure3", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "s1" in res.output and "20.025%" in res.output and "paper: 10%" in res.output
    for name in ("figure3.png", "figure3.csv", "figure3.md"):
        assert (tmp_path / name).stat().st_size > 0
    res = CliRunner().invoke(theory, ["figure3", "--out", str(tmp_path), "--json"])
    data = json.loads(res.output)
    assert data["scenarios"][1]["max_relative_1d"] == pytest.approx(0.04, abs=1e-4)


def test_plan_human_json_and_toml(tmp_path: Path) -> None:
    res = CliRunner().invoke(plan, PLAN_ARGS)
    assert res.exit_code == 0, res.output
    assert "positions" in res.output and "field of view" in res.output and "scan time" in res.output
    out = tmp_path / "plan.toml"
    res = CliRunner().invoke(plan, PLAN_ARGS + ["--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["filter"]["dual_support"] == [-2.0, 2.0] and data["exposure"]["passes"] == 2
    assert data["derived"]["positions"] == data["derived"]["x"]["count"] * data["derived"]["y"]["count"]
    assert tomllib.loads(out.read_text())["derived"]["total_s"] == pytest.approx(data["derived"]["total_s"])
    again = CliRunner().invoke(plan, ["--from", str(out), "--json"])
    assert json.loads(again.output)["derived"] == data["derived"]
    assert planner_io.load_plan(out).sensor.width_px == 640


@pytest.mark.parametrize(
    "args,message",
    [
        (["--sensor", "640by480", "--pitch-um", "5"], "--sensor"),
        (["--sensor", "640x480"], "--pitch-um is required"),
        (["--source-size", "30x10x5"], "--source-size"),
        (["--distance", "-3"], "filter.distance_mm"),
        (["--exposures", "100,abc"], "--exposures"),
        (["--support", "0"], "--support"),
    ],
)
def test_plan_bad_input_raises_input_error(args: list[str], message: str) -> None:
    merged = list(PLAN_ARGS)
    for k in range(0, len(args), 2):
        if args[k] in merged:
            i = merged.index(args[k])
            merged[i:i + 2] = args[k:k + 2]
        else:
            merged += args[k:k + 2]
    if args == ["--sensor", "640x480"]:
        i = merged.index("--pitch-um")
        del merged[i:i + 2]
    res = CliRunner().invoke(plan, merged)
    assert res.exit_code != 0 and isinstance(res.exception, InputError)
    assert message in str(res.exception)


def test_plan_missing_options() -> None:
    res = CliRunner().invoke(plan, ["--sensor", "imx477"])
    assert isinstance(res.exception, InputError) and "--basis" in str(res.exception)


def test_filters_design(tmp_path: Path) -> None:
    res = CliRunner().invoke(filters, ["design", "--basis", "bell", "--dual", "compact", "--support", "4",
                                       "--spacing-mm", "2", "--dpi", "600", "--split", "posneg", "--out",
                                       str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["support_h"] == [-2.0, 2.0] and data["biorth_error"] < 1e-9
    assert [p["name"] for p in data["passes"]] == ["positive", "negative"]
    assert data["other_split"]["split"] == "offset"
    manifest = json.loads(Path(data["manifest"]).read_text())
    for p in manifest["passes"]:
        with Image.open(tmp_path / p["files"]["png"]) as img:
            assert img.mode == "I;16" and img.size == (data["pixels"], data["pixels"])
            t = np.array(img) / 65535.0
        assert t.max() == 1.0 and t.min() >= 0.0


def test_filters_design_bad_input(tmp_path: Path) -> None:
    res = CliRunner().invoke(filters, ["design", "--basis", "bell", "--dual", "compact", "--spacing-mm", "2",
                                       "--out", str(tmp_path)])
    assert isinstance(res.exception, InputError) and "--support" in str(res.exception)
    res = CliRunner().invoke(filters, ["design", "--basis", "bell", "--support", "4", "--spacing-mm", "2",
                                       "--dpi", "0", "--out", str(tmp_path)])
    assert isinstance(res.exception, InputError) and "dpi" in str(res.exception)


@pytest.mark.integration  # a whole command or a long sweep
@pytest.mark.skipif(not ENTRY.exists(), reason=f"no installed entry point at {ENTRY}")
def test_entry_point_subprocess(tmp_path: Path) -> None:
    res = run_entry("theory", "figure3", "--out", str(tmp_path / "fig"))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "fig" / "figure3.png").is_file()
    res = run_entry("plan", *PLAN_ARGS, "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["derived"]["positions"] > 0
    res = run_entry("filters", "design", "--basis", "hat", "--dual", "compact", "--support", "3.5",
                    "--spacing-mm", "2", "--dpi", "300", "--split", "offset", "--out", str(tmp_path / "m"))
    assert res.returncode == 0, res.stderr
    assert "SNR vs open" in res.stdout


@pytest.mark.integration  # a whole command or a long sweep
@pytest.mark.skipif(not ENTRY.exists(), reason=f"no installed entry point at {ENTRY}")
def test_entry_point_bad_input_is_one_line_no_traceback(tmp_path: Path) -> None:
    for args in (["plan", *PLAN_ARGS[:-2], "--exposures", "-5"],
                 ["plan", "--from", str(tmp_path / "nope.toml")],
                 ["filters", "design", "--basis", "nosuch", "--support", "4", "--spacing-mm", "2",
                  "--out", str(tmp_path)],
                 ["filters", "design", "--basis", "hat", "--support", "3", "--spacing-mm", "2",  # no such dual
                  "--out", str(tmp_path)]):
        res = run_entry(*args)
        assert res.returncode == 2, (args, res.stderr)
        assert "Traceback" not in res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
