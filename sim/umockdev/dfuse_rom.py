#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Run commands against an emulated STM32F411 board whose ROM DfuSe bootloader is presented through umockdev.

    python3 sim/umockdev/dfuse_rom.py [options] -- COMMAND [ARG...] [';;' COMMAND [ARG...] ...]

The board has a flash (stm32_flash.Flash, loaded from --flash-in, saved to --flash-out at the end), an
application side and the ROM bootloader (dfuse_rom_model.DfuseRom). Application side:
  --app model (default): fw_app_model.FirmwareApp, which enumerates as the controller when the flash holds a
           valid image and reports that image's board id and version; needs the installed filtercam package.
  --app sim: the simulator engineer's filtercam-sim daemon through their bridge (run.py's Harness): the real
           firmware core answers; when it enters its bootloader the emulated ROM appears, and when the ROM is
           left with a valid image in flash the simulated controller is reset and comes back.
Commands run one after another in the same emulated world (';;' separates them), each with LD_PRELOAD and
UMOCKDEV_DIR set; --fault injects one-shot faults into the ROM (see dfuse_rom_model). Every event (detach,
erase, write, upload, leave, boot, faults, protocol violations) goes to --log as JSON lines. Exit status: the
last command's; --status-out FILE gets all of them as JSON. Needs python3-gi and gir1.2-umockdev-1.0
(Debian's /usr/bin/python3, or a venv with system site packages).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Any, Callable, Optional

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.append(os.path.join(HERE, "..", "..", "firmware", "image"))  # fcfiles, if filtercam is not installed

import fcsim_client as fc  # noqa: E402
import run  # noqa: E402  (the simulator engineer's harness: gi / UMockdev imports, Harness, daemon helpers)
from dfuse_world import Board, ModelWorld, SimWorld  # noqa: E402
from gi.repository import GLib, UMockdev  # noqa: E402
from model_nodes import Nodes  # noqa: E402
from stm32_flash import Flash  # noqa: E402

TICK_MS = 5
DEFAULT_SERIAL = "003600253234510F37383530"


class Runner:
    """Runs the commands one after another on the GLib main loop while the world ticks."""

    def __init__(self, commands: list[list[str]], env: dict[str, str]) -> None:
        self.commands, self.env = commands, env
        self.child: Optional[subprocess.Popen[bytes]] = None
        self.status: list[int] = []
        self.loop = GLib.MainLoop()

    def start_next(self) -> None:
        cmd = self.commands[len(self.status)]
        self.child = subprocess.Popen(cmd, env=self.env)
        GLib.child_watch_add(GLib.PRIORITY_DEFAULT, self.child.pid, self._exited)

    def _exited(self, _pid: int, wait_status: int) -> None:
        code = os.waitstatus_to_exitcode(wait_status)
        self.status.append(code if code >= 0 else 128 - code)
        self.child = None
        if len(self.status) < len(self.commands):
            self.start_next()
        else:
            self.loop.quit()

    def interrupt(self) -> None:
        if self.child is not None:
            self.child.send_signal(signal.SIGINT)

    def run(self, tick: Callable[[], None]) -> None:
        def on_tick() -> bool:
            try:
                tick()
            except fc.SimError as e:
                print(f"dfuse_rom: simulator unreachable: {e}", file=sys.stderr)
                self.loop.quit()
                return False
            return True

        def forward(signum: int) -> bool:
            if self.child is not None:
                self.child.send_signal(signum)
            return True

        sources = [GLib.timeout_add(TICK_MS, on_tick)]
        for sig in (signal.SIGINT, signal.SIGTERM):
            sources.append(GLib.unix_signal_add(GLib.PRIORITY_HIGH, sig, forward, sig))
        self.start_next()
        self.loop.run()
        for source in sources:  # they hold the world (and its codec objects) alive otherwise
            GLib.source_remove(source)


def split_commands(argv: list[str]) -> list[list[str]]:
    cmds: list[list[str]] = []
    cur: list[str] = []
    for a in argv:
        if a == ";;":
            cmds.append(cur)
            cur = []
        else:
            cur.append(a)
    cmds.append(cur)
    if not all(cmds):
        raise SystemExit("dfuse_rom.py: empty command (use: dfuse_rom.py [options] -- CMD ... [';;' CMD ...])")
    return cmds


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="dfuse_rom.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--app", choices=["model", "sim"], default="model")
    ap.add_argument("--start", choices=["auto", "app", "rom"], default="auto",
                    help="model: start in the application (needs a valid image) or in the ROM (auto: by the flash)")
    ap.add_argument("--serial", default=DEFAULT_SERIAL, help="24-hex-digit unique id of the model board")
    ap.add_argument("--flash-in", help="initial flash contents (512 KiB); default erased")
    ap.add_argument("--flash-out", help="write the flash here at the end")
    ap.add_argument("--log", help="JSON-lines event log")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@BLOCK[:replug=MS]",
                    help="verify|stall|corrupt|disconnect|interrupt at the N-th data block (repeatable)")
    ap.add_argument("--time-scale", type=float, default=0.05, help="ROM busy times relative to the real F411")
    ap.add_argument("--rom-no-serial", action="store_true", help="a ROM that exposes no serial number")
    ap.add_argument("--status-out", help="write every command's exit status here (JSON)")
    ap.add_argument("--daemon", help="--app sim: filtercam-sim binary")
    ap.add_argument("--client-lib", help="--app sim: libfcsimclient.so")
    ap.add_argument("--daemon-arg", action="append", default=[], metavar="ARG")
    ap.add_argument("--verbose", action="store_true", help="log every ioctl on stderr")
    ap.add_argument("command", nargs=argparse.REMAINDER)
    args = ap.parse_args(argv)
    args.command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not args.command:
        ap.error("no command given")
    return args


def uid_of(serial: str) -> tuple[int, int, int]:
    s = serial.strip().rjust(24, "0")
    return int(s[0:8], 16), int(s[8:16], 16), int(s[16:24], 16)


PRELOAD = "libumockdev-preload.so"


def ensure_preloaded() -> None:
    """Testbed.uevent() asks libudev *in this process* for the device, so this process must see the testbed's
    /sys as well: re-execute under libumockdev-preload (once; the children get it from run.child_env)."""
    if PRELOAD not in os.environ.get("LD_PRELOAD", "").split():
        env = dict(os.environ, LD_PRELOAD=" ".join(run.preload_libraries() + os.environ.get("LD_PRELOAD", "").split()))
        os.execve(sys.executable, [sys.executable, os.path.abspath(__file__), *sys.argv[1:]], env)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    commands = split_commands(args.command)
    logf = open(args.log, "a", encoding="utf-8") if args.log else None

    def log(op: str, **fields: Any) -> None:
        if logf:
            logf.write(json.dumps({"t": round(time.monotonic(), 4), "op": op, **fields}) + "\n")
            logf.flush()

    daemon = harness = None
    tmpdir = None
    try:
        flash = Flash(args.flash_in)
        if args.app == "sim":
            import tempfile
            tmpdir = tempfile.mkdtemp(prefix="fc-dfuse-")
            sock = os.path.join(tmpdir, "sim.sock")
            daemon_path = run.find_daemon(args.daemon)
            daemon = run.start_daemon(daemon_path, sock, args.daemon_arg)
            client = fc.Client(sock, args.client_lib or os.path.join(os.path.dirname(daemon_path), "libfcsimclient.so"))
            harness = run.Harness(client, args.verbose)
        else:
            sock = ""
            harness = None
        testbed = harness.testbed if harness else UMockdev.Testbed.new()
        counter = [100]

        def next_devnum() -> int:
            if harness:
                harness.next_devnum += 1
                return harness.next_devnum - 1
            counter[0] += 1
            return counter[0]

        nodes = Nodes(testbed, next_devnum, args.verbose)
        runner = Runner(commands, {})
        if harness:
            boards = {i: Board(f"b{i}", i + 1, uid_of(harness.client.info(i)[1]), flash if i == 0 else Flash(),
                               nodes, args, log, runner.interrupt) for i in range(harness.client.count())}
            world: Any = SimWorld(harness, boards)
        else:
            world = ModelWorld(Board("b0", 1, uid_of(args.serial), flash, nodes, args, log, runner.interrupt),
                               args.start)
        os.environ["LD_PRELOAD"] = " ".join(p for p in os.environ["LD_PRELOAD"].split() if p != PRELOAD)
        env = run.child_env(harness or _TestbedOnly(testbed), sock)  # type: ignore[arg-type]
        if not sock:
            env.pop("FILTERCAM_SIM_SOCKET", None)
        runner.env = env
        world.tick()
        runner.run(world.tick)
        nodes.close()
        world = None  # drop the models (and their codec objects) before the interpreter's shutdown checks
        if args.flash_out:
            flash.save(args.flash_out)
        if args.status_out:
            with open(args.status_out, "w", encoding="utf-8") as f:
                json.dump(runner.status, f)
        return runner.status[-1] if runner.status else 1
    except (OSError, RuntimeError, ValueError, fc.SimError) as e:
        print(f"dfuse_rom.py: {e}", file=sys.stderr)
        return 1
    finally:
        # The testbed removes its directory when it is finalised (as main() returns): detach the simulator's
        # nodes as run.Harness.close() does, but leave the directory to the testbed (removing it twice aborts).
        if harness:
            for st, _ in harness.devices.values():
                harness.testbed.detach_ioctl(st.devnode)
            harness.devices.clear()
        if daemon:
            daemon.terminate()
            daemon.wait(timeout=10)
        if tmpdir:
            import shutil
            shutil.rmtree(tmpdir, ignore_errors=True)
        if logf:
            logf.close()


class _TestbedOnly:
    """What run.child_env needs from a harness: its testbed."""

    def __init__(self, testbed: UMockdev.Testbed) -> None:
        self.testbed = testbed


if __name__ == "__main__":
    ensure_preloaded()
    sys.exit(main(sys.argv[1:]))
