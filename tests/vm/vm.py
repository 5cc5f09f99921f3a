# SPDX-License-Identifier: MIT
"""Run VM-tier scenarios: boot Debian's kernel under QEMU (software emulation) with the host's root shared
read-only, run tests/vm/scenarios/NAME.sh inside, return its exit status and keep its logs.

    python3 tests/vm/vm.py run NAME [NAME ...]   one VM boot per scenario; exit 0 if all passed
    python3 tests/vm/vm.py all                   every scenario in tests/vm/scenarios/ (also: run all)
    python3 tests/vm/vm.py list
    python3 tests/vm/vm.py image                 build (or find) the cached image, print its folder

Logs go to build/vm/NAME/ (console.log: the kernel's serial console; scenario.log: the scenario's output;
rc; uptime: guest seconds at the scenario's start and end). Exit status 77 (skipped) when
qemu-system-x86_64 is missing, never 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
SCENARIOS = HERE / "scenarios"
SKIP = 77
T0 = time.monotonic()
QEMU = "qemu-system-x86_64"

sys.path.insert(0, str(HERE))
import image  # noqa: E402


def scenario_names() -> list[str]:
    return sorted(p.stem for p in SCENARIOS.glob("*.sh"))


def held_back(name: str) -> str | None:
    """Why `all` does not run a scenario: its line '# not in all: REASON' (it still runs by name)."""
    for line in (SCENARIOS / f"{name}.sh").read_text().splitlines():
        if line.startswith("# not in all:"):
            return line.split(":", 1)[1].strip()
    return None


def out_root() -> Path:
    return Path(os.environ.get("FILTERCAM_VM_OUT", REPO / "build" / "vm"))


def qemu_command(img: Path, out: Path, memory_mb: int) -> list[str]:
    return [
        QEMU, "-accel", "tcg", "-cpu", "max", "-smp", "1", "-m", str(memory_mb),
        "-nodefaults", "-no-reboot", "-display", "none", "-monitor", "none",
        "-serial", f"file:{out / 'console.log'}",
        "-kernel", str(img / "vmlinux"), "-initrd", str(img / "initramfs.cpio"),
        # no_timer_check: under emulation on a loaded host the IO-APIC timer check's timing loop can miss its
        # ticks, and the kernel panics ("IO-APIC + timer doesn't work!") before init; the check is for real boards.
        "-append", "console=ttyS0 panic=-1 rdinit=/init loglevel=4 mitigations=off no_timer_check",
        # The host's root, read-only: the guest runs the project's build tree and Debian's tools from it.
        "-virtfs", "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap",
        # Where the job comes from and the logs and exit status go.
        "-virtfs", f"local,path={out},mount_tag=hostout,security_model=none",
    ]


def run_scenario(img: Path, name: str, timeout_s: float) -> tuple[int, float, float | None]:
    """Returns (exit status, wall seconds, guest seconds inside the scenario or None)."""
    script = SCENARIOS / f"{name}.sh"
    if not script.is_file():
        raise SystemExit(f"vm: no scenario {name!r} (have: {', '.join(scenario_names())})")
    out = out_root() / name
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    (out / "job").write_text(
        f"cd {REPO}\nexport FILTERCAM_REPO={REPO}\nexec sh {script}\n")
    t0 = time.monotonic()
    try:
        proc = subprocess.run(["nice", *qemu_command(img, out, 1024)], stdin=subprocess.DEVNULL,
                              stdout=open(out / "qemu.log", "wb"), stderr=subprocess.STDOUT, timeout=timeout_s)
        qemu_rc = proc.returncode
    except subprocess.TimeoutExpired:
        qemu_rc = None
    wall = time.monotonic() - t0
    rc_file = out / "rc"
    guest = None
    if (out / "uptime").exists():
        a, b = (float(x) for x in (out / "uptime").read_text().split())
        guest = b - a
    if qemu_rc is None:
        print(f"vm: {name}: timed out after {timeout_s:.0f} s (logs in {out})", file=sys.stderr)
        return 124, wall, guest
    if not rc_file.exists():
        print(f"vm: {name}: the guest stopped without an exit status (qemu {qemu_rc}); see {out}/console.log",
              file=sys.stderr)
        return 125, wall, guest
    return int(rc_file.read_text().strip() or 125), wall, guest


def report(name: str, rc: int, wall: float, guest: float | None) -> None:
    status = "PASS" if rc == 0 else f"FAIL (exit {rc})"
    inside = f"{guest:.1f} s in the scenario" if guest is not None else "no guest time"
    print(f"vm: {name}: {status}; {wall:.1f} s wall, {inside}; logs in {out_root() / name}", flush=True)
    if rc != 0:
        log = out_root() / name / "scenario.log"
        if log.exists():
            tail = log.read_text(errors="replace").splitlines()[-30:]
            print("\n".join(f"  | {line}" for line in tail), flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the named scenarios")
    r.add_argument("names", nargs="+")
    r.add_argument("--timeout", type=float, default=300.0, help="seconds per scenario (default 300)")
    a = sub.add_parser("all", help="run every scenario")
    a.add_argument("--timeout", type=float, default=300.0)
    a.add_argument("--budget", type=float, default=600.0,
                   help="seconds for the scenarios once the image is ready (default 600); exceeding it fails. "
                        "Building the image is setup, cached by package versions, and reported on its own")
    sub.add_parser("list", help="list the scenarios")
    sub.add_parser("image", help="build or find the cached image and print its folder")
    args = ap.parse_args()

    if args.cmd == "list":
        for n in scenario_names():
            why = held_back(n)
            print(n if why is None else f"{n}  (not in all: {why})")
        return 0
    if shutil.which(QEMU) is None:
        print(f"vm: {QEMU} not found (Debian package qemu-system-x86): VM tier skipped", file=sys.stderr)
        return SKIP
    img = image.ensure_image()
    print(f"vm: image {img.name} ready after {time.monotonic() - T0:.1f} s", file=sys.stderr, flush=True)
    if args.cmd == "image":
        print(img)
        return 0
    everything = args.cmd == "all" or args.names == ["all"]
    names = scenario_names() if everything else args.names
    if everything:
        for n in [n for n in names if held_back(n)]:
            print(f"vm: {n}: NOT RUN by all: {held_back(n)} (run it by name)", flush=True)
        names = [n for n in names if not held_back(n)]
    budget_end = time.monotonic() + getattr(args, "budget", float("inf"))
    failed = []
    for name in names:
        left = budget_end - time.monotonic()
        if left <= 0:
            print(f"vm: {name}: not run, the budget of {args.budget:.0f} s is spent", file=sys.stderr)
            failed.append(name)
            continue
        rc, wall, guest = run_scenario(img, name, min(args.timeout, left))
        report(name, rc, wall, guest)
        if rc != 0:
            failed.append(name)
    print(f"vm: {len(names) - len(failed)} of {len(names)} scenarios passed; {time.monotonic() - T0:.1f} s in all",
          flush=True)
    if failed:
        print(f"vm: failed: {' '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
