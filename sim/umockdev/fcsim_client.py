# SPDX-License-Identifier: MIT
"""ctypes binding of libfcsimclient.so: the C client of the filtercam-sim socket protocol (sim/SOCKET.md).

The protocol has one implementation, sim/src/client.c; this module only calls it. Used by the umockdev bridge
(under Debian's /usr/bin/python3) and by tests. Every method raises SimError on a negative status.
"""
from __future__ import annotations

import ctypes
import errno
import os
from typing import Optional, Sequence

# fc_result codes (filtercam/result.h) by name, read from the library's one table when it is loaded
_codes: dict[str, int] = {}


# What the kernel would report for a failed USB operation of the simulated device (the USB-facing calls claim,
# release, bulk_out, bulk_in and control return these as negative errno values, like the pure-Python device models)
_ERRNO = {"FC_ERR_STALL": errno.EPIPE, "FC_ERR_NO_DEVICE": errno.ENODEV, "FC_ERR_BUSY": errno.EBUSY,
          "FC_ERR_CAPACITY": errno.EOVERFLOW, "FC_ERR_INVALID_ARGUMENT": errno.EINVAL, "FC_ERR_AGAIN": errno.EAGAIN}


def _usb_status(rc: int) -> int:
    """A count (>= 0) unchanged; a failure as -errno."""
    return rc if rc >= 0 else -_ERRNO.get(_name(rc), errno.EIO)


def _name(status: int) -> str:
    return next((n for n, c in _codes.items() if c == status), f"status {status}")


def _read_codes(lib: ctypes.CDLL) -> None:
    lib.fc_result_name.restype = ctypes.c_char_p
    lib.fc_result_name.argtypes = [ctypes.c_int32]
    rc = 0
    while (name := lib.fc_result_name(rc).decode()) != "UNKNOWN":
        _codes[name] = rc
        rc -= 1


MAX_AXES = 4


class SimError(Exception):
    """A negative status (an fc_result) from the daemon or the connection."""

    def __init__(self, status: int, what: str, detail: str = "") -> None:
        self.status = status
        super().__init__(f"{what}: {_name(status)}{': ' + detail if detail else ''}")


class Info(ctypes.Structure):
    """struct fcsim_info."""

    _fields_ = [
        ("now_us", ctypes.c_uint64),
        ("attached", ctypes.c_bool),
        ("powered", ctypes.c_bool),
        ("bootloader", ctypes.c_bool),
        ("configuration", ctypes.c_uint8),
        ("boots", ctypes.c_uint32),
        ("usb_generation", ctypes.c_uint32),
        ("axes", ctypes.c_uint32),
        ("dropped_out", ctypes.c_uint64),
        ("dropped_in", ctypes.c_uint64),
        ("corrupted_out", ctypes.c_uint64),
        ("corrupted_in", ctypes.c_uint64),
    ]


class Setup(ctypes.Structure):
    """struct fcsim_setup."""

    _fields_ = [
        ("bmRequestType", ctypes.c_uint8),
        ("bRequest", ctypes.c_uint8),
        ("wValue", ctypes.c_uint16),
        ("wIndex", ctypes.c_uint16),
        ("wLength", ctypes.c_uint16),
    ]


class AxisState(ctypes.Structure):
    """struct fcsim_axis_state."""

    _fields_ = [
        ("steps", ctypes.c_int64),
        ("mm", ctypes.c_double),
        ("pressed", ctypes.c_bool * 2),
        ("level", ctypes.c_bool * 2),
        ("dir", ctypes.c_bool),
        ("enabled", ctypes.c_bool),
        ("pulses", ctypes.c_uint64),
        ("missed", ctypes.c_uint64),
        ("stalled", ctypes.c_uint64),
    ]


class TriggerPulse(ctypes.Structure):
    """struct fcsim_trigger_pulse."""

    _fields_ = [
        ("start_us", ctypes.c_uint64),
        ("end_us", ctypes.c_uint64),
        ("device_start_us", ctypes.c_uint64),
        ("start_mm", ctypes.c_double * MAX_AXES),
        ("end_mm", ctypes.c_double * MAX_AXES),
    ]


class IoState(ctypes.Structure):
    """struct fcsim_io_state."""

    _fields_ = [
        ("trigger", ctypes.c_bool),
        ("aux_on", ctypes.c_uint32),
        ("enabled", ctypes.c_uint32),
        ("aux_changes", ctypes.c_uint32),
        ("inputs", ctypes.c_uint32),
        ("pins", ctypes.c_uint32),
    ]


def _load(path: str) -> ctypes.CDLL:
    lib = ctypes.CDLL(path)
    c = ctypes
    p = c.c_void_p
    sigs = {
        "fcsim_client_connect": (c.c_int, [c.c_char_p, c.c_uint32, c.POINTER(p)]),
        "fcsim_client_close": (None, [p]),
        "fcsim_client_count": (c.c_uint, [p]),
        "fcsim_client_info": (c.c_int, [p, c.c_uint, c.POINTER(Info), c.c_char_p, c.c_size_t]),
        "fcsim_client_claim": (c.c_int, [p, c.c_uint]),
        "fcsim_client_release": (c.c_int, [p, c.c_uint]),
        "fcsim_client_bulk_out": (c.c_int, [p, c.c_uint, c.c_char_p, c.c_size_t]),
        "fcsim_client_bulk_in": (c.c_int, [p, c.c_uint, c.c_char_p, c.c_size_t, c.c_bool]),
        "fcsim_client_control": (c.c_int, [p, c.c_uint, c.POINTER(Setup), c.c_char_p]),
        "fcsim_client_descriptors": (c.c_int, [p, c.c_uint, c.c_char_p, c.c_size_t]),
        "fcsim_client_run": (c.c_int, [p, c.c_uint, c.c_uint64]),
        "fcsim_client_advance": (c.c_int, [p, c.c_uint, c.c_uint64, c.POINTER(c.c_uint64)]),
        "fcsim_client_axis": (c.c_int, [p, c.c_uint, c.c_uint, c.POINTER(AxisState)]),
        "fcsim_client_trigger_count": (c.c_int, [p, c.c_uint, c.POINTER(c.c_uint64)]),
        "fcsim_client_trigger_log": (c.c_int, [p, c.c_uint, c.c_uint64, c.POINTER(TriggerPulse), c.c_size_t]),
        "fcsim_client_io": (c.c_int, [p, c.c_uint, c.POINTER(IoState)]),
        "fcsim_client_set_input": (c.c_int, [p, c.c_uint, c.c_uint, c.c_bool]),
        "fcsim_client_inject_spec": (c.c_int, [p, c.c_uint, c.c_char_p, c.c_char_p, c.c_size_t]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    _read_codes(lib)
    return lib


def find_library(explicit: Optional[str] = None, near: Sequence[str] = ()) -> str:
    """Path of libfcsimclient.so: `explicit`, $FILTERCAM_SIM_CLIENT_LIB, a directory of `near` (the daemon's: the
    build puts both in build/<dir>/sim/, the wheel in filtercam/_sim/), or the parent of this file's folder."""
    for cand in (explicit, os.environ.get("FILTERCAM_SIM_CLIENT_LIB")):
        if cand:
            return cand
    here = os.path.dirname(os.path.abspath(__file__))
    for d in (*near, os.path.join(here, "..")):
        cand = os.path.join(d, "libfcsimclient.so")
        if os.path.exists(cand):
            return os.path.normpath(cand)
    raise FileNotFoundError("libfcsimclient.so not found: pass --client-lib or set FILTERCAM_SIM_CLIENT_LIB")


class Client:
    """One connection to a filtercam-sim daemon (thread-safe in C; keep one per thread for clarity)."""

    def __init__(self, socket_path: str, lib_path: Optional[str] = None, timeout_ms: int = 5000,
                 near: Sequence[str] = ()) -> None:
        self._lib = _load(find_library(lib_path, near))
        self._h = ctypes.c_void_p()
        rc = self._lib.fcsim_client_connect(socket_path.encode(), timeout_ms, ctypes.byref(self._h))
        if rc != _codes["FC_OK"]:
            raise SimError(rc, f"connect {socket_path}")

    def close(self) -> None:
        if self._h:
            self._lib.fcsim_client_close(self._h)
            self._h = ctypes.c_void_p()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check(self, rc: int, what: str) -> int:
        if rc < 0:
            raise SimError(rc, what)
        return rc

    def count(self) -> int:
        return int(self._lib.fcsim_client_count(self._h))

    def info(self, idx: int) -> tuple[Info, str]:
        info = Info()
        buf = ctypes.create_string_buffer(64)
        self._check(self._lib.fcsim_client_info(self._h, idx, ctypes.byref(info), buf, len(buf)), "info")
        return info, buf.value.decode()

    def claim(self, idx: int) -> int:
        """Claim interface 0; returns 0 or -errno (-EBUSY when another connection holds it) without raising."""
        return _usb_status(int(self._lib.fcsim_client_claim(self._h, idx)))

    def release(self, idx: int) -> int:
        return _usb_status(int(self._lib.fcsim_client_release(self._h, idx)))

    def bulk_out(self, idx: int, data: bytes) -> int:
        """len(data), or -errno (-EAGAIN, -ENODEV, -EPIPE for a stall, -EBUSY) — not raised."""
        return _usb_status(int(self._lib.fcsim_client_bulk_out(self._h, idx, data, len(data))))

    def bulk_in(self, idx: int, cap: int, run: bool = True) -> tuple[int, bytes]:
        """(status, data): status = len(data) >= 0, or -errno (-EAGAIN when nothing) — not raised."""
        buf = ctypes.create_string_buffer(max(cap, 1))
        rc = _usb_status(int(self._lib.fcsim_client_bulk_in(self._h, idx, buf, cap, run)))
        return rc, buf.raw[: rc if rc > 0 else 0]

    def control(self, idx: int, rt: int, req: int, value: int, index: int,
                data_or_len: bytes | int) -> tuple[int, bytes]:
        """(count or -errno, data): device-to-host when rt & 0x80 (data_or_len = wLength), else data_or_len = the
        data."""
        if rt & 0x80:
            length = int(data_or_len)  # type: ignore[arg-type]
            buf = ctypes.create_string_buffer(max(length, 1))
        else:
            payload = bytes(data_or_len)  # type: ignore[arg-type]
            length = len(payload)
            buf = ctypes.create_string_buffer(payload, max(length, 1))
        setup = Setup(rt, req, value, index, length)
        rc = _usb_status(int(self._lib.fcsim_client_control(self._h, idx, ctypes.byref(setup), buf)))
        return rc, buf.raw[: rc if (rc > 0 and rt & 0x80) else 0]

    def descriptors(self, idx: int) -> bytes:
        buf = ctypes.create_string_buffer(512)
        n = self._check(self._lib.fcsim_client_descriptors(self._h, idx, buf, len(buf)), "descriptors")
        return buf.raw[: min(n, len(buf))]

    def run(self, idx: int, max_us: int = 0) -> None:
        self._check(self._lib.fcsim_client_run(self._h, idx, max_us), "run")

    def advance(self, idx: int, us: int) -> int:
        now = ctypes.c_uint64()
        self._check(self._lib.fcsim_client_advance(self._h, idx, us, ctypes.byref(now)), "advance")
        return int(now.value)

    def axis(self, idx: int, axis: int) -> AxisState:
        st = AxisState()
        self._check(self._lib.fcsim_client_axis(self._h, idx, axis, ctypes.byref(st)), "axis")
        return st

    def trigger_count(self, idx: int) -> int:
        n = ctypes.c_uint64()
        self._check(self._lib.fcsim_client_trigger_count(self._h, idx, ctypes.byref(n)), "trigger_count")
        return int(n.value)

    def trigger_log(self, idx: int, first: int, cap: int = 256) -> list[TriggerPulse]:
        arr = (TriggerPulse * cap)()
        n = self._check(self._lib.fcsim_client_trigger_log(self._h, idx, first, arr, cap), "trigger_log")
        return list(arr[:n])

    def io(self, idx: int) -> IoState:
        st = IoState()
        self._check(self._lib.fcsim_client_io(self._h, idx, ctypes.byref(st)), "io")
        return st

    def set_input(self, idx: int, which: int, value: bool) -> None:
        self._check(self._lib.fcsim_client_set_input(self._h, idx, which, value), "set_input")

    def inject(self, idx: int, spec: str) -> None:
        err = ctypes.create_string_buffer(256)
        rc = int(self._lib.fcsim_client_inject_spec(self._h, idx, spec.encode(), err, len(err)))
        if rc < 0:
            raise SimError(rc, f"inject '{spec}'", err.value.decode(errors="replace"))
