# SPDX-License-Identifier: MIT
"""A fake GPIO chip behind the kernel's GPIO character-device interface (<linux/gpio.h>), for umockdev: chip and
line info, the v1 line-handle and line-event requests libgpiod 1.6 uses and the v2 line requests of libgpiod 2,
values, and edge events read() from the request's fd — so the real libgpiod runs unmodified against it.

Lines are wired like a test jig: an output drives the inputs wired to it (the camera's strobe follows its trigger),
and a wired input that changes queues an edge event, timestamped on CLOCK_MONOTONIC, for its requester.

What umockdev (0.17) cannot do as a kernel does, and what is done instead:
- A request returns a NEW file descriptor. The handler cannot create one in the client, so it returns the client's
  own descriptor of the chip (found in /proc/<pid>/fd), which umockdev already routes to this handler; ioctls and
  read() on the "line fd" then arrive here on the chip's connection. Hence one request per open chip descriptor
  (fc_gpio opens a chip per role), and closing the request closes the chip descriptor (libgpiod then closes it a
  second time and ignores the EBADF).
- poll() is not intercepted by umockdev's preload. umockdev backs the node with a pty, so readiness is made real:
  while any request of the chip has events queued, one byte waits in the pty (written to its master, drained
  through a slave descriptor of this process when the queue empties), and poll() on the client's descriptor
  reports exactly that. It is per chip, not per request: a second edge request on the same chip may see a
  wake-up with nothing to read (read() then answers EAGAIN, which fc_gpio treats as no event).
- umockdev 0.17 does not tell the handler when the client closes its descriptor (client-vanished is never
  emitted). So each request keeps a duplicate of the client's open file description (pidfd_getfd(2)) and a
  request counts as released once kcmp(2) finds that description no longer at its descriptor number — checked
  before any new request, so a line a closed descriptor held is free again, as with the kernel.
"""
from __future__ import annotations

import ctypes
import errno
import os
import platform
import struct
import time
import tty
from dataclasses import dataclass, field
from typing import Optional

import gi

gi.require_version("UMockdev", "1.0")
from gi.repository import UMockdev  # noqa: E402

# ioctl numbers (x86_64 and every 64-bit Linux ABI), from <linux/gpio.h>.
GPIO_GET_CHIPINFO_IOCTL = 0x8044B401
GPIO_GET_LINEINFO_IOCTL = 0xC048B402
GPIO_GET_LINEHANDLE_IOCTL = 0xC16CB403
GPIO_GET_LINEEVENT_IOCTL = 0xC030B404
GPIOHANDLE_GET_LINE_VALUES_IOCTL = 0xC040B408
GPIOHANDLE_SET_LINE_VALUES_IOCTL = 0xC040B409
GPIO_V2_GET_LINEINFO_IOCTL = 0xC100B405
GPIO_V2_GET_LINE_IOCTL = 0xC250B407
GPIO_V2_LINE_GET_VALUES_IOCTL = 0xC010B40E
GPIO_V2_LINE_SET_VALUES_IOCTL = 0xC010B40F

# v1 flags
V1_INFO_KERNEL, V1_INFO_IS_OUT, V1_INFO_ACTIVE_LOW = 1, 2, 4
V1_REQ_INPUT, V1_REQ_OUTPUT, V1_REQ_ACTIVE_LOW = 1, 2, 4
V1_EV_RISING, V1_EV_FALLING = 1, 2
# v2 flags and attribute ids
V2_USED, V2_ACTIVE_LOW, V2_INPUT, V2_OUTPUT, V2_RISING, V2_FALLING = 1, 2, 4, 8, 16, 32
V2_ATTR_FLAGS, V2_ATTR_VALUES = 1, 2
EVENT_RISING, EVENT_FALLING = 1, 2   # the same ids in v1 and v2

CHIPINFO_SIZE, V1_LINEINFO_SIZE, V1_HANDLE_SIZE, V1_EVENTREQ_SIZE = 68, 72, 364, 48
V2_LINEINFO_SIZE, V2_REQ_SIZE, V2_VALUES_SIZE = 256, 592, 16
V1_EVENT_SIZE, V2_EVENT_SIZE = 16, 48


def _cstr(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode()


def _pad(s: str, n: int) -> bytes:
    return s.encode()[: n - 1].ljust(n, b"\0")


@dataclass
class Line:
    name: str
    phys: int = 0                       # the level on the pin
    owner: Optional[object] = None      # the Request holding it
    drives: list["Line"] = field(default_factory=list)  # inputs wired to this line


@dataclass
class Request:
    """One line request (v1 handle, v1 event or v2), held by one client connection."""

    lines: list[Line]
    consumer: str
    output: bool
    active_low: list[bool]
    edges: int                          # bit 0 rising, bit 1 falling
    v2: bool
    events: list[bytes] = field(default_factory=list)
    seqno: int = 0

    def logical(self, i: int) -> int:
        return self.lines[i].phys ^ int(self.active_low[i])


class Chip:
    """A chip: name (gpiochipN), label and named lines, with the jig's wiring."""

    def __init__(self, index: int, label: str, names: list[str]) -> None:
        self.index, self.name, self.label = index, f"gpiochip{index}", label
        self.lines = [Line(n) for n in names]

    def line(self, name: str) -> Line:
        return next(ln for ln in self.lines if ln.name == name)

    def record(self) -> str:
        """The umockdev record: the device node with major:minor, in the "gpio" bus (as libgpiod checks)."""
        return "\n".join([
            f"P: /devices/platform/gpio-fake.{self.index}/{self.name}",
            f"N: {self.name}",
            f"E: DEVNAME=/dev/{self.name}",
            "E: SUBSYSTEM=gpio",
            "E: MAJOR=254",
            f"E: MINOR={self.index}",
            f"A: dev=254:{self.index}\\n",   # with sysfs's trailing newline, which libgpiod 1.6 strips
            "",
        ])


def wire(src: Line, dst: Line) -> None:
    """dst (an input) follows src (an output)."""
    src.drives.append(dst)
    dst.phys = src.phys


def _set_phys(line: Line, level: int) -> None:
    """A pin changes level: wired inputs follow, and their requesters get edge events."""
    if line.phys == level:
        return
    line.phys = level
    for dst in line.drives:
        before = dst.phys
        dst.phys = level
        req = dst.owner
        if not isinstance(req, Request) or before == level:
            continue
        i = req.lines.index(dst)
        rising = req.logical(i) == 1
        if not req.edges & (1 if rising else 2):
            continue
        req.seqno += 1
        kind = EVENT_RISING if rising else EVENT_FALLING
        ts = time.monotonic_ns()
        offset = _chip_of[id(dst)].lines.index(dst)
        if req.v2:
            req.events.append(struct.pack("<QIIII24x", ts, kind, offset, req.seqno, req.seqno))
        else:
            req.events.append(struct.pack("<QI4x", ts, kind))


_chip_of: dict[int, Chip] = {}   # id(line) → its chip, for event offsets
_handlers: list["ChipHandler"] = []   # every chip's handler: readiness is refreshed after any level change


_libc = ctypes.CDLL(None, use_errno=True)
SYS_PIDFD_GETFD, SYS_KCMP = {"x86_64": (438, 312), "aarch64": (438, 272)}[platform.machine()]
KCMP_FILE = 0


@dataclass
class Holder:
    """Where a request's descriptor lives in the client, and our duplicate of its open file description."""

    pid: int
    fd: int
    dup: int

    @staticmethod
    def grab(pid: int, fd: int) -> "Holder":
        pidfd = os.pidfd_open(pid)
        try:
            dup = _libc.syscall(SYS_PIDFD_GETFD, pidfd, fd, 0)
        finally:
            os.close(pidfd)
        if dup < 0:
            raise OSError(ctypes.get_errno(), "pidfd_getfd")
        return Holder(pid, fd, dup)

    def alive(self) -> bool:
        """The client still has this open file description at this descriptor number."""
        return _libc.syscall(SYS_KCMP, os.getpid(), self.pid, KCMP_FILE, self.dup, self.fd) == 0

    def drop(self) -> None:
        os.close(self.dup)


class ChipHandler(UMockdev.IoctlBase):
    """The character device of one chip; per client connection at most one request (see the module comment)."""

    def __init__(self, chip: Chip, node_path: str, master_fd: int, log: bool = False) -> None:
        super().__init__()
        self.chip, self.node_path, self.master_fd, self.log = chip, node_path, master_fd, log
        self.requests: dict[object, Request] = {}   # client connection → its request
        self.holders: dict[object, Holder] = {}      # client connection → its descriptor
        self.ready = False
        # Our own slave descriptor: raw mode (no echo, a byte is readable at once) and the drain of the ready byte.
        self.slave_fd = os.open(os.path.realpath(node_path), os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.slave_fd)
        for ln in chip.lines:
            _chip_of[id(ln)] = chip
        _handlers.append(self)

    def close(self) -> None:
        for client in list(self.holders):
            self._release(client)
        os.close(self.slave_fd)
        _handlers.remove(self)

    def refresh_ready(self) -> None:
        """One byte in the pty while any request of this chip has events queued, none otherwise."""
        want = any(r.events for r in self.requests.values())
        if want and not self.ready:
            os.write(self.master_fd, b"E")
        elif not want and self.ready:
            try:
                while os.read(self.slave_fd, 64):
                    pass
            except BlockingIOError:
                pass
        self.ready = want

    # ---- the client's descriptor of this chip, and requests whose descriptor was closed
    def _reap(self) -> None:
        for client in [c for c, h in self.holders.items() if not h.alive()]:
            self._release(client)

    def _client_fd(self, client: object) -> Optional[Holder]:
        """The client's descriptor of this chip: open on our pty, not held by a live request."""
        target = os.path.realpath(self.node_path)   # umockdev backs a character device with a pty
        held = {(h.pid, h.fd) for h in self.holders.values()}
        found: list[tuple[int, int]] = []
        for pid in filter(str.isdigit, os.listdir("/proc")):
            if int(pid) == os.getpid():
                continue   # our own slave descriptor of the pty
            try:
                for fd in os.listdir(f"/proc/{pid}/fd"):
                    if os.readlink(f"/proc/{pid}/fd/{fd}") == target and (int(pid), int(fd)) not in held:
                        found.append((int(pid), int(fd)))
            except OSError:
                continue   # a process that went away or is not ours
        if not found:
            return None
        pid, fd = max(found, key=lambda pf: pf[1])   # the most recently opened descriptor of this chip
        return Holder.grab(pid, fd)

    def _release(self, client: object) -> None:
        req = self.requests.pop(client, None)
        if req:
            for ln in req.lines:
                ln.owner = None
        holder = self.holders.pop(client, None)
        if holder:
            holder.drop()

    # ---- ioctls
    def _chipinfo(self, arg: object) -> tuple[int, int]:
        data = _pad(self.chip.name, 32) + _pad(self.chip.label, 32) + struct.pack("<I", len(self.chip.lines))
        arg.resolve(0, CHIPINFO_SIZE).update(0, data)  # type: ignore[attr-defined]
        return 0, 0

    def _line_flags(self, ln: Line) -> tuple[bool, bool, bool, int, str]:
        req = ln.owner if isinstance(ln.owner, Request) else None
        if not req:
            return False, False, False, 0, ""
        i = req.lines.index(ln)
        return True, req.output, req.active_low[i], req.edges, req.consumer

    def _v1_lineinfo(self, arg: object) -> tuple[int, int]:
        d = arg.resolve(0, V1_LINEINFO_SIZE)  # type: ignore[attr-defined]
        off = struct.unpack_from("<I", bytes(d.retrieve()))[0]
        if off >= len(self.chip.lines):
            return -1, errno.EINVAL
        ln = self.chip.lines[off]
        used, out, low, _, consumer = self._line_flags(ln)
        flags = (V1_INFO_KERNEL if used else 0) | (V1_INFO_IS_OUT if out else 0) | (V1_INFO_ACTIVE_LOW if low else 0)
        d.update(0, struct.pack("<II", off, flags) + _pad(ln.name, 32) + _pad(consumer, 32))
        return 0, 0

    def _v2_lineinfo(self, arg: object) -> tuple[int, int]:
        d = arg.resolve(0, V2_LINEINFO_SIZE)  # type: ignore[attr-defined]
        off = struct.unpack_from("<I", bytes(d.retrieve()), 64)[0]
        if off >= len(self.chip.lines):
            return -1, errno.EINVAL
        ln = self.chip.lines[off]
        used, out, low, edges, consumer = self._line_flags(ln)
        flags = ((V2_USED if used else 0) | (V2_OUTPUT if out else V2_INPUT) | (V2_ACTIVE_LOW if low else 0) |
                 (V2_RISING if edges & 1 else 0) | (V2_FALLING if edges & 2 else 0))
        info = _pad(ln.name, 32) + _pad(consumer, 32) + struct.pack("<IIQ", off, 0, flags)
        d.update(0, info.ljust(V2_LINEINFO_SIZE, b"\0"))
        return 0, 0

    def _grant(self, client: object, offsets: list[int], req: Request) -> tuple[int, int]:
        """Common part of every request: lines free, one request per connection, the fd to return."""
        self._reap()
        if client in self.requests:
            return -1, errno.EBUSY   # the fake's limit: one request per open chip descriptor
        if any(o >= len(self.chip.lines) for o in offsets) or not offsets:
            return -1, errno.EINVAL
        if any(self.chip.lines[o].owner is not None for o in offsets):
            return -1, errno.EBUSY
        holder = self._client_fd(client)
        if holder is None:
            return -1, errno.EIO
        for ln in req.lines:
            ln.owner = req
        self.requests[client] = req
        self.holders[client] = holder
        return holder.fd, 0

    def _v1_handle(self, client: object, arg: object) -> tuple[int, int]:
        d = arg.resolve(0, V1_HANDLE_SIZE)  # type: ignore[attr-defined]
        raw = bytes(d.retrieve())
        n = struct.unpack_from("<I", raw, 356)[0]
        if not 0 < n <= 64:
            return -1, errno.EINVAL
        offsets = list(struct.unpack_from(f"<{n}I", raw, 0))
        flags = struct.unpack_from("<I", raw, 256)[0]
        output = bool(flags & V1_REQ_OUTPUT)
        if output == bool(flags & V1_REQ_INPUT):
            return -1, errno.EINVAL
        if any(o >= len(self.chip.lines) for o in offsets):
            return -1, errno.EINVAL
        low = bool(flags & V1_REQ_ACTIVE_LOW)
        req = Request([self.chip.lines[o] for o in offsets], _cstr(raw[324:356]), output, [low] * n, 0, False)
        fd, err = self._grant(client, offsets, req)
        if fd < 0:
            return fd, err
        if output:
            for i, ln in enumerate(req.lines):
                _set_phys(ln, raw[260 + i] ^ int(low))
        d.update(360, struct.pack("<i", fd))
        return 0, 0

    def _v1_event(self, client: object, arg: object) -> tuple[int, int]:
        d = arg.resolve(0, V1_EVENTREQ_SIZE)  # type: ignore[attr-defined]
        raw = bytes(d.retrieve())
        off, hflags, eflags = struct.unpack_from("<III", raw, 0)
        if off >= len(self.chip.lines) or hflags & V1_REQ_OUTPUT or not eflags & 3:
            return -1, errno.EINVAL
        req = Request([self.chip.lines[off]], _cstr(raw[12:44]), False, [bool(hflags & V1_REQ_ACTIVE_LOW)],
                      eflags & 3, False)
        fd, err = self._grant(client, [off], req)
        if fd < 0:
            return fd, err
        d.update(44, struct.pack("<i", fd))
        return 0, 0

    def _v2_request(self, client: object, arg: object) -> tuple[int, int]:
        d = arg.resolve(0, V2_REQ_SIZE)  # type: ignore[attr-defined]
        raw = bytes(d.retrieve())
        n = struct.unpack_from("<I", raw, 560)[0]
        if not 0 < n <= 64:
            return -1, errno.EINVAL
        offsets = list(struct.unpack_from(f"<{n}I", raw, 0))
        if any(o >= len(self.chip.lines) for o in offsets):
            return -1, errno.EINVAL
        cfg = 288
        flags = [struct.unpack_from("<Q", raw, cfg)[0]] * n
        values = [0] * n
        nattrs = struct.unpack_from("<I", raw, cfg + 8)[0]
        for a in range(nattrs):
            aid, _, val, mask = struct.unpack_from("<IIQQ", raw, cfg + 32 + 24 * a)
            for i in range(n):
                if mask >> i & 1:
                    if aid == V2_ATTR_FLAGS:
                        flags[i] = val
                    elif aid == V2_ATTR_VALUES:
                        values[i] = val >> i & 1
        output = bool(flags[0] & V2_OUTPUT)
        if any(bool(f & V2_OUTPUT) != output or bool(f & V2_INPUT) == output for f in flags):
            return -1, errno.EINVAL   # this fake takes one direction per request
        edges = (1 if flags[0] & V2_RISING else 0) | (2 if flags[0] & V2_FALLING else 0)
        req = Request([self.chip.lines[o] for o in offsets], _cstr(raw[256:288]), output,
                      [bool(f & V2_ACTIVE_LOW) for f in flags], edges, True)
        fd, err = self._grant(client, offsets, req)
        if fd < 0:
            return fd, err
        if output:
            for i, ln in enumerate(req.lines):
                _set_phys(ln, values[i] ^ int(req.active_low[i]))
        d.update(588, struct.pack("<i", fd))
        return 0, 0

    def _values(self, client: object, arg: object, size: int, write: bool, v2: bool) -> tuple[int, int]:
        req = self.requests.get(client)
        if req is None or req.v2 != v2:
            return -1, errno.ENOTTY   # a chip descriptor without a request of this kind
        d = arg.resolve(0, size)  # type: ignore[attr-defined]
        raw = bytes(d.retrieve())
        n = len(req.lines)
        if v2:
            bits, mask = struct.unpack("<QQ", raw)
            if write:
                if not req.output:
                    return -1, errno.EPERM
                for i in range(n):
                    if mask >> i & 1:
                        _set_phys(req.lines[i], (bits >> i & 1) ^ int(req.active_low[i]))
                return 0, 0
            out = sum(req.logical(i) << i for i in range(n) if mask >> i & 1)
            d.update(0, struct.pack("<Q", out))
            return 0, 0
        if write:
            if not req.output:
                return -1, errno.EPERM
            for i in range(n):
                _set_phys(req.lines[i], raw[i] ^ int(req.active_low[i]))
            return 0, 0
        d.update(0, bytes(req.logical(i) for i in range(n)))
        return 0, 0

    def dispatch(self, client: object, req: int, arg: object) -> tuple[int, int]:
        if req == GPIO_GET_CHIPINFO_IOCTL:
            return self._chipinfo(arg)
        if req == GPIO_GET_LINEINFO_IOCTL:
            return self._v1_lineinfo(arg)
        if req == GPIO_V2_GET_LINEINFO_IOCTL:
            return self._v2_lineinfo(arg)
        if req == GPIO_GET_LINEHANDLE_IOCTL:
            return self._v1_handle(client, arg)
        if req == GPIO_GET_LINEEVENT_IOCTL:
            return self._v1_event(client, arg)
        if req == GPIO_V2_GET_LINE_IOCTL:
            return self._v2_request(client, arg)
        if req in (GPIOHANDLE_GET_LINE_VALUES_IOCTL, GPIOHANDLE_SET_LINE_VALUES_IOCTL):
            return self._values(client, arg, 64, req == GPIOHANDLE_SET_LINE_VALUES_IOCTL, False)
        if req in (GPIO_V2_LINE_GET_VALUES_IOCTL, GPIO_V2_LINE_SET_VALUES_IOCTL):
            return self._values(client, arg, V2_VALUES_SIZE, req == GPIO_V2_LINE_SET_VALUES_IOCTL, True)
        return -1, errno.ENOTTY

    def do_handle_ioctl(self, client: object) -> bool:
        req = client.get_request()  # type: ignore[attr-defined]
        res, err = self.dispatch(client, req, client.get_arg())  # type: ignore[attr-defined]
        for h in _handlers:
            h.refresh_ready()
        if self.log:
            print(f"gpio fake {self.chip.name}: ioctl {req:08x} -> {res} errno {err}", flush=True)
        client.complete(res, err)  # type: ignore[attr-defined]
        return True

    def do_handle_read(self, client: object) -> bool:
        """read() of edge events: whole events only, EAGAIN when none is queued (see the module comment)."""
        req = self.requests.get(client)
        arg = client.get_arg()  # type: ignore[attr-defined]
        size = len(bytes(arg.retrieve()))
        if req is None or req.edges == 0:
            client.complete(-1, errno.EINVAL)  # type: ignore[attr-defined]
            return True
        each = V2_EVENT_SIZE if req.v2 else V1_EVENT_SIZE
        if size < each:
            client.complete(-1, errno.EINVAL)  # type: ignore[attr-defined]
            return True
        if not req.events:
            client.complete(-1, errno.EAGAIN)  # type: ignore[attr-defined]
            return True
        k = min(size // each, len(req.events))
        data = b"".join(req.events[:k])
        del req.events[:k]
        self.refresh_ready()
        arg.update(0, data)  # type: ignore[attr-defined]
        client.complete(len(data), 0)  # type: ignore[attr-defined]
        return True
