#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Run a command against the simulated filtercam controllers presented as real USB devices (umockdev).

    /usr/bin/python3 sim/umockdev/run.py [options] -- COMMAND [ARG...]

Starts filtercam-sim (or uses --socket), creates a umockdev testbed with one USB device per controller
(VID/PID/serial and descriptors from the simulator), runs COMMAND with LD_PRELOAD=libumockdev-preload.so,
UMOCKDEV_DIR and FILTERCAM_SIM_SOCKET (so the command can also inject faults and observe the head), answers its
usbdevfs ioctls on the GLib main loop, follows unplug / replug / reset of the simulated devices, and exits with
COMMAND's status. Must run under Debian's /usr/bin/python3 (python3-gi, gir1.2-umockdev-1.0).
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from typing import Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

try:
    import gi

    gi.require_version("UMockdev", "1.0")
    from gi.repository import GLib, UMockdev
except (ImportError, ValueError) as e:  # the harness cannot work at all: say exactly why
    print(f"run.py: umockdev is not available ({e}); install python3-gi and gir1.2-umockdev-1.0", file=sys.stderr)
    sys.exit(77)

import bridge  # noqa: E402
import fcsim_client as fc  # noqa: E402

BUSNUM = 1
POLL_MS = 10


def find_daemon(explicit: Optional[str]) -> str:
    """filtercam-sim: --daemon, $FILTERCAM_SIM_DAEMON, next to this package, or on PATH."""
    here = os.path.dirname(os.path.abspath(__file__))
    for cand in (explicit, os.environ.get("FILTERCAM_SIM_DAEMON"), os.path.join(here, "..", "filtercam-sim")):
        if cand and os.access(cand, os.X_OK):
            return os.path.normpath(cand)
    found = shutil.which("filtercam-sim")
    if found:
        return found
    raise FileNotFoundError("filtercam-sim not found: pass --daemon or set FILTERCAM_SIM_DAEMON")


def start_daemon(path: str, sock: str, extra: list[str]) -> subprocess.Popen[str]:
    """Start the daemon and wait for its ready line."""
    proc = subprocess.Popen([path, "--socket", sock, *extra], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if "listening on" not in line:
        proc.wait(timeout=10)
        raise RuntimeError(f"filtercam-sim did not start (exit {proc.returncode})")
    return proc


class Harness:
    """Testbed + one device per attached controller, kept in step with the simulator."""

    def __init__(self, client: fc.Client, log: bool) -> None:
        self.client = client
        self.log = log
        self.testbed = UMockdev.Testbed.new()
        self.devices: dict[int, tuple[bridge.DeviceState, bridge.UsbHandler]] = {}
        self.next_devnum = 2
        self.retired: list[str] = []

    def _add(self, idx: int, generation: int, serial: str) -> None:
        st = bridge.DeviceState(idx, generation, BUSNUM, self.next_devnum, serial)
        self.next_devnum += 1
        st.syspath = f"/sys/devices/pci0000:00/0000:00:14.0/usb{BUSNUM}/{BUSNUM}-{idx + 1}"
        st.devnode = f"/dev/bus/usb/{BUSNUM:03d}/{st.devnum:03d}"
        handler = bridge.UsbHandler(self.client, st, self.log)
        # The ioctl socket first: a program that enumerates the new device at once must find it answering.
        self.testbed.attach_ioctl(st.devnode, handler)
        if not self.testbed.add_from_string(bridge.device_record(st, self.client.descriptors(idx))):
            raise RuntimeError("umockdev refused the device record")
        self.devices[idx] = (st, handler)

    def _remove(self, idx: int) -> None:
        st, handler = self.devices.pop(idx)
        handler.fail_all()
        self.testbed.remove_device(st.syspath)
        # The socket stays until close(): a program that enumerated the device just before it went can still open
        # the node and must get ENODEV from the gone handler, not a refused connection (which umockdev's preload
        # turns into an exit). Device numbers are never reused, so a kept socket cannot meet a new device.
        self.retired.append(st.devnode)

    def sync(self) -> None:
        """Add devices that (re)appeared, remove those that vanished or re-enumerated. No uevent is sent: umockdev
        resolves a uevent's device through the real /sys unless the sender runs under its preload, which breaks
        the ioctl channel of this process; so a program sees a new device on its next enumeration (libusb: a new
        context), and a removed one through its transfers failing with NO_DEVICE."""
        for idx in range(self.client.count()):
            info, serial = self.client.info(idx)
            present = info.attached and not info.bootloader
            have = self.devices.get(idx)
            if have and (not present or have[0].generation != info.usb_generation):
                self._remove(idx)
                have = None
            if present and not have:
                self._add(idx, info.usb_generation, serial)

    def close(self) -> None:
        for idx in list(self.devices):
            st, _ = self.devices.pop(idx)
            self.retired.append(st.devnode)
        for devnode in self.retired:
            self.testbed.detach_ioctl(devnode)
        shutil.rmtree(self.testbed.get_root_dir(), ignore_errors=True)


def preload_libraries() -> list[str]:
    """What LD_PRELOAD must hold for a process under the testbed: umockdev's preload library.

    (liblttng-ust used to be preloaded too: while libcamera, which brings it, was linked into filtercam._core, its
    listener threads started inside Python's dlopen and met umockdev's socket() wrapper resolving the real function
    under the same loader lock, and the import deadlocked. libcamera is now the module libfiltercam-libcamera.so,
    loaded only by a libcamera: URI or a camera list, which no process under the testbed does.)"""
    return ["libumockdev-preload.so"]


def preloaded_env(umockdev_dir: str) -> dict[str, str]:
    """This process's environment with preload_libraries() first in LD_PRELOAD, for a child under the testbed."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(preload_libraries() + env.get("LD_PRELOAD", "").split())
    env["UMOCKDEV_DIR"] = umockdev_dir  # set at C level only: pass it explicitly
    # A sanitizer-instrumented child cannot have its runtime first in the library list under LD_PRELOAD.
    asan = env.get("ASAN_OPTIONS", "")
    env["ASAN_OPTIONS"] = "verify_asan_link_order=0" + (":" + asan if asan else "")
    return env


def child_env(harness: Harness, sock: str) -> dict[str, str]:
    env = preloaded_env(harness.testbed.get_root_dir())
    env["FILTERCAM_SIM_SOCKET"] = sock
    return env


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="run.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--socket", help="use a running filtercam-sim at this socket instead of starting one")
    ap.add_argument("--daemon", help="filtercam-sim binary to start")
    ap.add_argument("--client-lib", help="path of libfcsimclient.so")
    ap.add_argument("--daemon-arg", action="append", default=[], metavar="ARG",
                    help="extra option for the started daemon, e.g. --daemon-arg=--controllers=2")
    ap.add_argument("--verbose", action="store_true", help="log every ioctl on stderr")
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- COMMAND [ARG...]")
    args = ap.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd:
        ap.error("no command given (use: run.py [options] -- COMMAND ...)")

    tmpdir = tempfile.mkdtemp(prefix="fcsim-umockdev-")
    daemon: Optional[subprocess.Popen[str]] = None
    harness: Optional[Harness] = None
    try:
        sock = args.socket
        near: list[str] = []
        if not sock:
            sock = os.path.join(tmpdir, "sim.sock")
            path = find_daemon(args.daemon)
            near.append(os.path.dirname(path))
            daemon = start_daemon(path, sock, args.daemon_arg)
        client = fc.Client(sock, args.client_lib, near=near)
        harness = Harness(client, args.verbose)
        harness.sync()
        loop = GLib.MainLoop()
        child = subprocess.Popen(cmd, env=child_env(harness, sock))
        status: list[int] = []

        def on_exit(pid: int, wait_status: int) -> None:
            status.append(os.waitstatus_to_exitcode(wait_status))
            loop.quit()

        def on_tick() -> bool:
            try:
                harness.sync()  # type: ignore[union-attr]
            except fc.SimError as e:
                print(f"run.py: simulator unreachable: {e}", file=sys.stderr)
                return False
            return True

        def forward(signum: int) -> bool:
            child.send_signal(signum)
            return True

        GLib.child_watch_add(GLib.PRIORITY_DEFAULT, child.pid, on_exit)
        GLib.timeout_add(POLL_MS, on_tick)
        for sig in (signal.SIGINT, signal.SIGTERM):
            GLib.unix_signal_add(GLib.PRIORITY_HIGH, sig, forward, sig)
        loop.run()
        client.close()
        code = status[0] if status else 1
        return code if code >= 0 else 128 - code
    except (FileNotFoundError, RuntimeError, fc.SimError) as e:
        print(f"run.py: {e}", file=sys.stderr)
        return 1
    finally:
        if harness:
            harness.close()
        if daemon:
            daemon.terminate()
            try:
                daemon.wait(timeout=10)
            except subprocess.TimeoutExpired:
                daemon.kill()
                daemon.wait()
        shutil.rmtree(tmpdir, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
