#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Run a command against fake GPIO chips presented as /dev/gpiochipN by umockdev (gpio_chip.py answers the GPIO
character-device ioctls and reads), so that the real libgpiod — 1.6 or 2 — runs unmodified.

    /usr/bin/python3 sim/umockdev/run_gpio.py [--verbose] -- COMMAND [ARG...]

The test jig (line names as a device tree would give them):
  gpiochip0 "fake-soc":      GPIO0, CAM_TRIGGER, CAM_STROBE, LIGHT_RELAY, INTERLOCK, JIG_INTERLOCK, GPIO6, GPIO7
  gpiochip1 "fake-expander": EXP_RELAY, EXP_SENSE, SIMCAM_TRIGGER
  wiring: CAM_TRIGGER → CAM_STROBE (the camera's strobe follows its trigger), JIG_INTERLOCK → INTERLOCK (the jig
  opens and closes the enclosure), EXP_RELAY → EXP_SENSE, LIGHT_RELAY → GPIO6 (the relay's state can be read back),
  CAM_TRIGGER → SIMCAM_TRIGGER (the simulated camera's trigger input, filtercam/camera_sim.h gpio_line; on the other
  chip, because the fake's poll readiness is per chip and the host's strobe request is on gpiochip0).
Exits with COMMAND's status, 77 if umockdev is not available. Must run under Debian's /usr/bin/python3.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

try:
    import gi

    gi.require_version("UMockdev", "1.0")
    from gi.repository import GLib, UMockdev
except (ImportError, ValueError) as e:
    print(f"run_gpio.py: umockdev is not available ({e}); install python3-gi and gir1.2-umockdev-1.0", file=sys.stderr)
    sys.exit(77)

import gpio_chip  # noqa: E402
from run import preloaded_env  # noqa: E402


def jig() -> list[gpio_chip.Chip]:
    soc = gpio_chip.Chip(0, "fake-soc", ["GPIO0", "CAM_TRIGGER", "CAM_STROBE", "LIGHT_RELAY", "INTERLOCK",
                                         "JIG_INTERLOCK", "GPIO6", "GPIO7"])
    exp = gpio_chip.Chip(1, "fake-expander", ["EXP_RELAY", "EXP_SENSE", "SIMCAM_TRIGGER"])
    gpio_chip.wire(soc.line("CAM_TRIGGER"), soc.line("CAM_STROBE"))
    gpio_chip.wire(soc.line("JIG_INTERLOCK"), soc.line("INTERLOCK"))
    gpio_chip.wire(soc.line("LIGHT_RELAY"), soc.line("GPIO6"))
    gpio_chip.wire(exp.line("EXP_RELAY"), exp.line("EXP_SENSE"))
    gpio_chip.wire(soc.line("CAM_TRIGGER"), exp.line("SIMCAM_TRIGGER"))
    return [soc, exp]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="run_gpio.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--verbose", action="store_true", help="log every ioctl")
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- COMMAND [ARG...]")
    args = ap.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd:
        ap.error("no command given (use: run_gpio.py [options] -- COMMAND ...)")
    testbed = UMockdev.Testbed.new()
    root = testbed.get_root_dir()
    handlers = []
    try:
        for chip in jig():
            if not testbed.add_from_string(chip.record()):
                raise RuntimeError(f"umockdev refused the record of {chip.name}")
            node = f"/dev/{chip.name}"
            handler = gpio_chip.ChipHandler(chip, os.path.join(root, node.lstrip("/")), testbed.get_dev_fd(node),
                                            args.verbose)
            testbed.attach_ioctl(node, handler)
            handlers.append((node, handler))
        env = preloaded_env(root)
        loop = GLib.MainLoop()
        child = subprocess.Popen(cmd, env=env)
        status: list[int] = []

        def on_exit(pid: int, wait_status: int) -> None:
            status.append(os.waitstatus_to_exitcode(wait_status))
            loop.quit()

        def forward(signum: int) -> bool:
            child.send_signal(signum)
            return True

        GLib.child_watch_add(GLib.PRIORITY_DEFAULT, child.pid, on_exit)
        for sig in (signal.SIGINT, signal.SIGTERM):
            GLib.unix_signal_add(GLib.PRIORITY_HIGH, sig, forward, sig)
        loop.run()
        code = status[0] if status else 1
        return code if code >= 0 else 128 - code
    except RuntimeError as e:
        print(f"run_gpio.py: {e}", file=sys.stderr)
        return 1
    finally:
        for node, handler in handlers:
            testbed.detach_ioctl(node)
            handler.close()
        del testbed  # its finaliser removes the testbed directory


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
