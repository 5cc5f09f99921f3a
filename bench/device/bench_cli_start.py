# SPDX-License-Identifier: MIT
"""Time the start of `filtercam` commands in fresh interpreters: this tree's installed package against a baseline
package directory (`pip install --no-deps --target DIR` of an earlier commit, e.g. main before the lazy command
group). Each command runs as `python -c "from filtercam.cli import main; main()" ARGS` with the package taken from
the baseline directory or from the installed one; rounds are interleaved (baseline, candidate, baseline, …) and each
side is reported best-of-N with the ratio candidate/baseline, and the interpreter's own start (`python -c pass`) as
the floor. `gantry --device none info` runs the whole start of a gantry command (command group, gantry module,
extension, transport choice) and ends at "no controller found" (exit 2), so it needs no controller.

    .venv/bin/python bench/device/bench_cli_start.py --baseline DIR [--rounds 7]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

COMMANDS = {
    "gantry --device none info": ["gantry", "--device", "none", "info"],
    "gantry --device none stop": ["gantry", "--device", "none", "stop"],
    "--version": ["--version"],
}
MAIN = "from filtercam.cli import main; main()"


def run(args: list[str], pythonpath: str | None) -> float:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *args], capture_output=True, env=env, check=False)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", required=True, help="directory holding the baseline filtercam package")
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    floor = float("inf")
    best = {(cmd, side): float("inf") for cmd in COMMANDS for side in ("baseline", "candidate")}
    for _ in range(args.rounds):
        floor = min(floor, run(["-c", "pass"], None))
        for cmd, argv in COMMANDS.items():
            best[cmd, "baseline"] = min(best[cmd, "baseline"], run(["-c", MAIN, *argv], args.baseline))
            best[cmd, "candidate"] = min(best[cmd, "candidate"], run(["-c", MAIN, *argv], None))
    print(f"python -c pass: best of {args.rounds} {floor:.3f} s")
    for cmd in COMMANDS:
        b, c = best[cmd, "baseline"], best[cmd, "candidate"]
        print(f"filtercam {cmd:28s} baseline {b:7.3f} s  candidate {c:7.3f} s  ratio candidate/baseline {c / b:.3f}  "
              f"(above the interpreter's start: {(c - floor) / (b - floor):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
