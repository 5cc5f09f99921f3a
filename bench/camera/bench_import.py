# SPDX-License-Identifier: MIT
"""Time `import filtercam` and `import filtercam._core` (the C extension, which the package imports on first use and
every command that touches the C library loads) in fresh interpreters: this tree's installed package against a
baseline package directory (e.g. one installed with `pip install --no-deps --target DIR` from the commit before
libcamera became a lazily loaded module). Rounds are interleaved (baseline, candidate, baseline, …) and each side is
reported best-of-N, with the ratio candidate/baseline and whether libcamera / liblttng-ust were mapped afterwards.

    .venv/bin/python bench/camera/bench_import.py --baseline DIR [--rounds 15]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = """
import time
t = time.perf_counter()
import filtercam
t_pkg = time.perf_counter() - t
import filtercam._core
dt = time.perf_counter() - t
maps = open("/proc/self/maps").read()
import json
print(json.dumps({"s": dt, "pkg_s": t_pkg, "file": filtercam.__file__, "libcamera": "/libcamera.so" in maps,
                  "lttng": "/liblttng-ust" in maps}))
"""


def one(pythonpath: str | None) -> dict[str, object]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, check=True)
    result: dict[str, object] = json.loads(out.stdout)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", required=True, help="directory holding the baseline filtercam package")
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    sides = {"baseline": args.baseline, "candidate": None}
    best = {name: float("inf") for name in sides}
    best_pkg = dict(best)
    last: dict[str, dict[str, object]] = {}
    for _ in range(args.rounds):
        for name, path in sides.items():
            r = one(path)
            best[name] = min(best[name], float(r["s"]))  # type: ignore[arg-type]
            best_pkg[name] = min(best_pkg[name], float(r["pkg_s"]))  # type: ignore[arg-type]
            last[name] = r
    for name in sides:
        r = last[name]
        print(f"{name:9s} best of {args.rounds}: import filtercam {best_pkg[name] * 1e3:6.1f} ms, + filtercam._core "
              f"{best[name] * 1e3:7.1f} ms  ({r['file']}; libcamera loaded: "
              f"{r['libcamera']}, lttng-ust loaded: {r['lttng']})")
    print(f"ratio candidate/baseline (filtercam + _core): {best['candidate'] / best['baseline']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
