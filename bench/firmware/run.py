#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Step-interrupt cost of the firmware core, in instructions per interrupt, and the aggregate step rate it allows.

Three independent counts of the same scenario (bench/firmware/isr_bench.c: a 240 mm 3-axis straight-line move at
1000 steps/mm, axes allowed 50 kHz each, so the planner's 100 kHz aggregate cap holds them at 33 kHz each; either
with staggered steps -- axes of slightly different lengths, almost one axis per interrupt, the worst case for the
aggregate rate -- or with coincident steps -- equal lengths, three axes per interrupt):

  x86-64, callgrind   mean over the full move (inclusive instructions of bench_isr / calls);
  x86-64, ptrace      exact count of every traced call (single-stepping; a shortened move, a uniform sample plus
                      every call that can end a profile phase), giving worst, p99 and median;
  Cortex-M4, QEMU     the firmware's own instruction set: the scenario cross-compiled with the firmware's flags,
                      run on QEMU's netduinoplus2 (Cortex-M4) with -icount, so SysTick counts exactly in
                      proportion to executed instructions; calibrated in the same run against 1000 NOPs.

Every count is also given as a ratio to the baseline measured in the same run: the irreducible interrupt (one
step() and one timer_arm() through the HAL). Instruction counts are exact; cycles are not: the rate needs an
assumed cycles-per-instruction (CPI) of the STM32F411 at 96 MHz, printed for CPI 1.0, 1.5 and 2.0, plus
40 cycles per interrupt for exception entry/exit (12 + 12 on a Cortex-M4 without FP context) and the port's IRQ
handler (clear the flag, call fw_core_step_isr).

Usage: bench/firmware/run.py [--build DIR] [--no-ptrace] [--ptrace-scale N] [--ptrace-stride N]
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CPU_HZ = 96_000_000
IRQ_OVERHEAD_CYCLES = 40
ARM_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os", "-ffunction-sections",
             "-fdata-sections", "-std=c11", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter"]


def run(cmd: list[str], both: bool = False, **kw: object) -> str:
    """Run a command, return its stdout (and stderr if `both`); exit with its stderr on failure."""
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)  # type: ignore[call-overload]
    if p.returncode != 0:
        sys.exit(f"run.py: {' '.join(cmd[:3])} failed:\n{p.stderr.strip()}")
    return p.stdout + p.stderr if both else p.stdout


def kv(line: str) -> dict[str, str]:
    """key=value tokens of one output line."""
    return dict(m.groups() for m in re.finditer(r"(\w+)=(\S+)", line))


def build_host(build: Path) -> Path:
    run(["cmake", "-S", str(ROOT), "-B", str(build), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=MinSizeRel",
         "-DFILTERCAM_BUILD_TESTS=OFF"])
    run(["cmake", "--build", str(build), "--target", "fw_bench_isr"])
    return build / "bench" / "firmware" / "fw_bench_isr"


def callgrind(binary: Path, build: Path, scenario: str) -> dict[str, float]:
    out = build / f"callgrind.{scenario}.out"
    stdout = run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", "--toggle-collect=bench_isr",
                  "--toggle-collect=bench_isr_baseline", str(binary), "run", scenario, "1"])
    info = kv(stdout)
    ann = run(["callgrind_annotate", "--inclusive=yes", str(out)])
    incl: dict[str, int] = {}
    for line in ann.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([^)]*\)\s+\S*:(bench_isr(?:_baseline)?)\s", line)
        if m:
            incl[m.group(2)] = int(m.group(1).replace(",", ""))
    calls = int(info["isr_calls"])
    return {"calls": calls, "steps_per_call": int(info["steps"]) / calls, "mean": incl["bench_isr"] / calls,
            "baseline": incl["bench_isr_baseline"] / calls}


def ptrace(binary: Path, scenario: str, scale: int, stride: int) -> dict[str, float]:
    lines = run([str(binary), "ptrace", scenario, str(scale), str(stride)]).splitlines()
    info = kv(lines[0]) | kv(lines[-1])
    return {"calls": int(info["isr_calls"]), "steps_per_call": int(info["steps"]) / int(info["isr_calls"]),
            "traced": int(info["traced_calls"]), "mean": float(info["mean_traced"]), "median": int(info["median"]),
            "p99": int(info["p99"]), "worst": int(info["worst"]), "baseline": float(info["baseline"])}


def arm(build: Path) -> list[dict[str, float]]:
    if not shutil.which("arm-none-eabi-gcc") or not shutil.which("qemu-system-arm"):
        return []
    elf = build / "isr_bench_m4.elf"
    src = ([str(p) for p in sorted((ROOT / "firmware/core/src").glob("*.c"))] +
           [str(p) for p in sorted((ROOT / "protocol/src").glob("*.c"))] +
           [str(ROOT / f) for f in ("bench/firmware/isr_bench.c", "bench/firmware/arm/startup.c",
                                    "bench/firmware/arm/main.c", "firmware/ports/stm32f411/qemu/semihost.c")])
    inc = [f"-I{ROOT / d}" for d in ("firmware/core/include", "firmware/hal", "protocol/include",
                                     "firmware/ports/stm32f411/qemu", "bench/firmware")]
    run(["arm-none-eabi-gcc", *ARM_FLAGS, *inc, *src, "-T", str(ROOT / "bench/firmware/arm/bench.ld"),
         "-nostartfiles", "--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections", "-o", str(elf)])
    out = run(["qemu-system-arm", "-M", "netduinoplus2", "-display", "none", "-monitor", "none", "-serial", "null",
               "-semihosting-config", "enable=on,target=native", "-icount", "shift=3,sleep=off", "-kernel", str(elf)],
              both=True, timeout=600)  # semihosting output may come on either stream
    lines = [kv(line) for line in out.splitlines() if "=" in line]
    per_instr = int(lines[0]["calib_ticks_per_1000_instr"]) / 1000.0
    res = []
    for d in lines[1:]:
        calls = int(d["isr_calls"])
        res.append({"scenario": d.get("scenario", "?"), "scale": int(d["scale"]), "calls": calls,
                    "steps_per_call": int(d["steps"]) / calls, "mean": int(d["sum_ticks"]) / calls / per_instr,
                    "median": int(d["median_ticks"]) / per_instr, "p99": int(d["p99_ticks"]) / per_instr,
                    "worst": int(d["worst_ticks"]) / per_instr, "worst_call": int(d["worst_call"]),
                    "baseline": int(d["baseline_ticks_x1000"]) / 1000.0 / per_instr})
    return res


def rate(instr: float, steps_per_call: float, cpi: float) -> float:
    """Aggregate steps/s at CPU_HZ if the CPU did nothing but step interrupts of this cost."""
    return CPU_HZ / (instr * cpi + IRQ_OVERHEAD_CYCLES) * steps_per_call


def fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.0f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=ROOT / "build" / "bench-firmware")
    ap.add_argument("--no-ptrace", action="store_true", help="skip the (slow) single-stepping count")
    ap.add_argument("--ptrace-scale", type=int, default=20, help="move length divisor for the ptrace run")
    ap.add_argument("--ptrace-stride", type=int, default=10, help="trace every n-th call besides phase ends")
    a = ap.parse_args()
    binary = build_host(a.build)
    rows: list[tuple[str, dict[str, float]]] = []
    for sc in ("staggered", "coincident"):
        rows.append((f"x86-64 callgrind  {sc:10s} full", callgrind(binary, a.build, sc)))
    if not a.no_ptrace and os.uname().machine == "x86_64":
        rows.append((f"x86-64 ptrace     staggered  1/{a.ptrace_scale}",
                     ptrace(binary, "staggered", a.ptrace_scale, a.ptrace_stride)))
    for d in arm(a.build):
        size = "full" if d["scale"] == 1 else f"1/{d['scale']:.0f}"
        rows.append((f"Cortex-M4 QEMU    {d['scenario']:10s} {size}", d))
    print("Step interrupt (fw_core_step_isr via the bench HAL), instructions per call, -Os as the firmware build")
    print(f"{'':36s} {'mean':>6s} {'median':>6s} {'p99':>6s} {'worst':>6s} {'base':>5s} {'mean/base':>9s} "
          f"{'steps/call':>10s}")
    for name, r in rows:
        print(f"{name:36s} {fmt(r['mean']):>6s} {fmt(r.get('median')):>6s} {fmt(r.get('p99')):>6s} "
              f"{fmt(r.get('worst')):>6s} {fmt(r['baseline']):>5s} {r['mean'] / r['baseline']:9.1f} "
              f"{r['steps_per_call']:10.3f}")
    m4 = [r for n, r in rows if n.startswith("Cortex-M4") and r.get("scale") == 1]
    if m4:
        print(f"\nImplied aggregate step rate at {CPU_HZ / 1e6:.0f} MHz if the CPU did nothing else "
              f"(cycles/call = CPI x Cortex-M4 instructions + {IRQ_OVERHEAD_CYCLES}):")
        for r in m4:
            rates = ", ".join(f"CPI {c}: {rate(r['mean'], r['steps_per_call'], c) / 1e3:.0f} kHz"
                              for c in (1.0, 1.5, 2.0))
            print(f"  {r['scenario']:10s} (mean {r['mean']:.0f} instr, {r['steps_per_call']:.2f} steps/call): {rates}")
        st = next((r for r in m4 if r["scenario"] == "staggered"), m4[0])
        load = 100_000 / rate(st["mean"], st["steps_per_call"], 1.5) * 100
        print(f"  CPU share of the step interrupt at the planner's 100 kHz aggregate cap (staggered, CPI 1.5): "
              f"{load:.0f} %; worst single call {st['worst']:.0f} instr = "
              f"{(st['worst'] * 1.5 + IRQ_OVERHEAD_CYCLES) / CPU_HZ * 1e6:.1f} us at CPI 1.5")
        for r in m4:
            where = run([str(binary), "probe", r["scenario"], "1", str(r["worst_call"])]).strip()
            print(f"  worst {r['scenario']} call: {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
