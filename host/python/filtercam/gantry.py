# SPDX-License-Identifier: MIT
"""filtercam.Gantry: drive the gantry controller (real board over USB, or the simulator) from Python.

Lengths are millimetres at this interface (the wire carries micrometres); times are microseconds. Every
blocking call releases the GIL; long waits run in short slices so Ctrl-C (KeyboardInterrupt) is honoured.

    with Gantry.open(transport="socket:/tmp/filtercam-sim.sock") as g:
        g.home()
        g.move({0: 120.0, 1: 40.0})
        g.trigger(width_us=1000)
        for ev in g.events(timeout=1.0):
            print(ev.name, ev.fields)
"""
from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from filtercam.device_errors import DeviceError, fault_error
from filtercam.errors import InputError

SLICE_MS = 100  # longest uninterruptible wait inside a blocking Python call
MAX_AXES = 4


def _core() -> Any:
    from filtercam import _core as core

    return core


def _state_bits() -> dict[str, int]:
    return {name: value for value, name, _doc in _core().protocol_states()}


@dataclass(frozen=True)
class Event:
    """One event: a device event (``kind == "device"``, ``name`` e.g. "MOVE_DONE") or a connection event
    ("disconnected", "reconnected" with the fresh status in ``fields``, "lost", "resync_failed")."""

    kind: str
    name: str
    fields: dict[str, Any]
    received_us: int
    device_us: int | None
    host_us: int | None
    host_bound_us: float | None
    lost: int = 0

    @staticmethod
    def _from(d: Mapping[str, Any]) -> "Event":
        msg = dict(d["message"] or {})
        name = str(msg.pop("name", d["kind"].upper()))
        msg.pop("seq", None)
        return Event(kind=str(d["kind"]), name=name, fields=msg, received_us=int(d["received_us"]),
                     device_us=d["device_us"], host_us=d["host_us"], host_bound_us=d["host_bound_us"],
                     lost=int(d["lost"]))


@dataclass(frozen=True)
class Status:
    """The controller's complete status (GET_STATUS)."""

    state: str
    fault: str
    homed: tuple[bool, ...]
    moving: tuple[bool, ...]
    limits: tuple[tuple[bool, bool], ...]
    position_mm: npt.NDArray[np.float64]
    inputs: int
    outputs: int
    queue_depth: int
    watchdog_ms: int
    current_move_id: int | None
    device_us: int
    raw: dict[str, Any] = field(repr=False)

    @staticmethod
    def _from(d: Mapping[str, Any]) -> "Status":
        states = {v: n for n, v in _state_bits().items()}
        faults = {c: n for c, n, _m, _r in _core().protocol_faults()}
        return Status(
            state=states.get(d["state"], str(d["state"])),
            fault=faults.get(d["fault"], str(d["fault"])),
            homed=tuple(bool(d["homed_mask"] >> a & 1) for a in range(MAX_AXES)),
            moving=tuple(bool(d["moving_mask"] >> a & 1) for a in range(MAX_AXES)),
            limits=tuple((bool(d["limit_mask"] >> 2 * a & 1), bool(d["limit_mask"] >> (2 * a + 1) & 1))
                         for a in range(MAX_AXES)),
            position_mm=np.asarray(d["position_um"], dtype=np.float64) / 1000.0,
            inputs=int(d["inputs"]), outputs=int(d["outputs"]), queue_depth=int(d["queue_depth"]),
            watchdog_ms=int(d["watchdog_ms"]),
            current_move_id=None if d["current_move_id"] == 0xFFFF else int(d["current_move_id"]),
            device_us=int(d["time_us"]), raw=dict(d))


class Gantry:
    """One session with a gantry controller. Open with :meth:`Gantry.open`; use as a context manager.

    Thread-safety: every method may be called from any thread; callbacks registered with :meth:`on_event`
    run on the library's worker thread.
    """

    def __init__(self, handle: Any) -> None:
        self._h = handle
        self._move_ids = itertools.count(1)
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[Event], None]] = []

    # ------------------------------------------------------------------ session
    @classmethod
    def open(cls, serial: str | None = None, transport: str = "usb", *, heartbeat_ms: int = 250,
             watchdog_ms: int | None = None, clock_sync_ms: int = 1000, queue_len: int = 256) -> "Gantry":
        """Open a controller: ``transport`` is "usb", "socket:PATH" (the filtercam-sim daemon), "uart:PATH" (a
        serial line: a tty or an emulator's serial port on a Unix socket) or "sim" (an in-process simulator);
        ``serial`` selects one controller (None: the first). ``watchdog_ms`` arms the device watchdog with every
        heartbeat (None: leave it as configured on the device)."""
        if transport not in ("usb", "sim", "sim:realtime") and not transport.startswith(("socket:", "uart:")):
            raise InputError(f"unknown transport {transport!r}: use usb, socket:PATH, uart:PATH or sim")
        handle = _core().GantryHandle(transport, serial, heartbeat_ms, -1 if watchdog_ms is None else watchdog_ms,
                                      clock_sync_ms, queue_len)
        return cls(handle)

    def close(self) -> None:
        """End the session (idempotent)."""
        self._h.close()

    def __enter__(self) -> "Gantry":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def serial(self) -> str:
        """The controller's USB serial number."""
        return str(self._h.serial)

    @property
    def description(self) -> str:
        """Where the controller is (transport, bus address or socket, serial)."""
        return str(self._h.describe)

    @property
    def connected(self) -> bool:
        """True while the session is established (False between an unplug and the re-identification)."""
        return bool(self._h.connected)

    def identity(self) -> dict[str, Any]:
        """IDENTIFY_RSP of this session: protocol and firmware versions, axes, queue size, capabilities."""
        d = dict(self._h.identity())
        d.pop("seq", None)
        d.pop("name", None)
        return d

    def capabilities(self) -> list[str]:
        """Names of the capability bits the controller reports (e.g. CAMERA_TRIGGER, SIMULATED)."""
        caps = int(self.identity()["capabilities"])
        return [name for bit, name in _core().capability_names() if caps >> bit & 1]

    def clock(self) -> dict[str, Any]:
        """The current mapping of device µs to host CLOCK_MONOTONIC µs (rate, error bound, samples)."""
        return dict(self._h.clock())

    def device_to_host_us(self, device_us: int) -> tuple[int, float] | None:
        """Map a device time to host CLOCK_MONOTONIC µs and its error bound (None before any sample)."""
        r = self._h.device_to_host(device_us)
        return None if r is None else (int(r[0]), float(r[1]))

    def stats(self) -> dict[str, int]:
        """Client statistics (requests, retransmissions, timeouts, events, reconnects, ...)."""
        return dict(self._h.stats())

    def set_heartbeat(self, interval_ms: int, watchdog_ms: int | None = None) -> None:
        """Change the keep-alive (interval 0 stops it, so an armed device watchdog will expire)."""
        self._h.set_heartbeat(interval_ms, -1 if watchdog_ms is None else watchdog_ms)

    def wait_connected(self, timeout: float | None = None) -> bool:
        """Wait until the session is re-established after a replug; False on timeout."""
        return self._slices(timeout, lambda ms: bool(self._h.wait_connected(ms)))

    # ------------------------------------------------------------------ commands (one per protocol request)
    def _req(self, name: str, **fields: Any) -> dict[str, Any]:
        return dict(self._h.request(name, fields))

    def identify(self) -> dict[str, Any]:
        """IDENTIFY again (new device session; re-checks the protocol version)."""
        self._req("identify", host_major=_core().protocol_version()[0], host_minor=_core().protocol_version()[1])
        return self.identity()

    def status(self) -> Status:
        """GET_STATUS."""
        return Status._from(self._req("get_status"))

    def configure_axis(self, axis: int, *, steps_per_mm: float, travel_mm: tuple[float, float],
                       max_velocity_mm_s: float, max_accel_mm_s2: float, home_fast_mm_s: float,
                       home_slow_mm_s: float, home_backoff_mm: float = 2.0, home_position_mm: float = 0.0,
                       backlash_mm: float = 0.0, settle_us: int = 0, flags: int = 0) -> None:
        """CONFIGURE_AXIS: the mechanics of one axis (RAM; :meth:`config_save` persists)."""
        um = lambda mm: int(round(mm * 1000.0))  # noqa: E731
        self._req("configure_axis", axis=axis, flags=flags, steps_per_mm_milli=int(round(steps_per_mm * 1000)),
                  travel_min_um=um(travel_mm[0]), travel_max_um=um(travel_mm[1]),
                  max_velocity_um_s=um(max_velocity_mm_s), max_accel_um_s2=um(max_accel_mm_s2),
                  home_fast_um_s=um(home_fast_mm_s), home_slow_um_s=um(home_slow_mm_s),
                  home_backoff_um=um(home_backoff_mm), home_position_um=um(home_position_mm),
                  backlash_um=um(backlash_mm), settle_us=settle_us)

    def home(self, axes: Sequence[int] | None = None, *, wait: bool = True, timeout: float | None = 120.0) -> Status:
        """HOME the given axes (None: all the controller has); with wait, until homing ends. Raises
        DeviceFaultError if homing fails."""
        n = int(self.identity()["axis_count"]) if axes is None else 0
        mask = sum(1 << a for a in (range(n) if axes is None else axes))
        self._req("home", axis_mask=mask)
        if wait:
            self._wait_not({"HOMING"}, timeout)
        return self.status()

    def move(self, target_mm: Mapping[int, float] | Sequence[float], *, move_id: int | None = None,
             max_velocity_mm_s: float = 0.0, max_accel_mm_s2: float = 0.0, trigger: bool = False,
             trigger_width_us: int = 1000, trigger_count: int = 1, trigger_interval_us: int = 0,
             wait: bool = True, timeout: float | None = 300.0) -> dict[str, Any]:
        """MOVE to absolute targets (mm; a mapping axis -> mm, or a sequence for axes 0..n-1). Optionally fire
        the camera trigger after the move settled. With wait, returns the MOVE_DONE fields (result, position);
        else the MOVE_QUEUED fields. Raises DeviceFaultError if the move was aborted by a fault."""
        targets = dict(target_mm) if isinstance(target_mm, Mapping) else dict(enumerate(target_mm))
        if not targets or any(not 0 <= a < MAX_AXES for a in targets):
            raise InputError(f"axes must be 0..{MAX_AXES - 1}")
        with self._lock:
            mid = next(self._move_ids) % 0xFFFF if move_id is None else move_id
        um = [0] * MAX_AXES
        for a, mm in targets.items():
            um[a] = int(round(float(mm) * 1000.0))
        q = self._req("move", move_id=mid, axis_mask=sum(1 << a for a in targets), flags=1 if trigger else 0,
                      target_um=um, max_velocity_um_s=int(round(max_velocity_mm_s * 1000)),
                      max_accel_um_s2=int(round(max_accel_mm_s2 * 1000)),
                      trigger_width_us=trigger_width_us if trigger else 0,
                      trigger_count=trigger_count if trigger else 0,
                      trigger_interval_us=trigger_interval_us if trigger else 0)
        if not wait:
            return {k: v for k, v in q.items() if k not in ("name", "seq")}
        done = self._slices(timeout, lambda ms: self._h.wait_move(mid, ms))
        if done is None:
            raise DeviceError(f"move {mid} did not finish within {timeout} s")
        if done["result"] == 2:
            st = self.status()
            raise fault_error(int(st.raw["fault"]), st.state)
        return {k: v for k, v in done.items() if k not in ("name", "seq")}

    def stop(self) -> None:
        """STOP: decelerate, flush the queue (positions stay valid)."""
        self._req("stop")

    def estop(self) -> None:
        """ESTOP: stop at once, outputs off, positions lost."""
        self._req("estop")

    def clear_fault(self) -> None:
        """CLEAR_FAULT (raises CausePersistsError while the cause is present)."""
        self._req("clear_fault")

    def trigger(self, width_us: int = 1000, count: int = 1, interval_us: int = 0) -> None:
        """TRIGGER: fire the camera trigger now (count pulses)."""
        self._req("trigger", width_us=width_us, count=count, interval_us=interval_us)

    def set_aux(self, mask: int, value: int) -> dict[str, int]:
        """SET_AUX: outputs = (outputs & ~mask) | (value & mask); returns outputs and inputs."""
        r = self._req("set_aux", mask=mask, value=value)
        return {"outputs": int(r["outputs"]), "inputs": int(r["inputs"])}

    def get_aux(self) -> dict[str, int]:
        """GET_AUX: auxiliary outputs and inputs."""
        r = self._req("get_aux")
        return {"outputs": int(r["outputs"]), "inputs": int(r["inputs"])}

    def heartbeat(self, timeout_ms: int) -> None:
        """HEARTBEAT with a watchdog timeout (normally automatic; see set_heartbeat)."""
        self._req("heartbeat", timeout_ms=timeout_ms)

    def config_read(self, key: int | str) -> int:
        """CONFIG_READ a key (number or name, e.g. "QUEUE_LOW_MARK" or "axis0.steps_per_mm_milli")."""
        return int(self._req("config_read", key=config_key(key))["value"])

    def config_write(self, key: int | str, value: int) -> int:
        """CONFIG_WRITE (RAM); returns the value now in effect."""
        return int(self._req("config_write", key=config_key(key), value=value)["value"])

    def config_save(self) -> None:
        """CONFIG_SAVE: persist the configuration to flash."""
        self._req("config_save")

    def clock_query(self) -> int:
        """CLOCK_QUERY: the device clock in µs since boot."""
        return int(self._req("clock_query")["time_us"])

    def reboot(self) -> None:
        """REBOOT the controller (the session reconnects; positions are lost)."""
        self._req("reboot", magic=0x54424F52)

    def detach(self) -> None:
        """DETACH into the DFU bootloader (for firmware updates)."""
        self._req("detach", magic=0x55464644)

    # ------------------------------------------------------------------ events
    def events(self, timeout: float | None = None) -> Iterator[Event]:
        """Iterate over events as they arrive; stops after `timeout` s without an event (None: never)."""
        while True:
            d = self._slices(timeout, lambda ms: self._h.next_event(ms))
            if d is None:
                return
            yield Event._from(d)

    def next_event(self, timeout: float | None = None) -> Event | None:
        """The next event, or None after `timeout` s."""
        d = self._slices(timeout, lambda ms: self._h.next_event(ms))
        return None if d is None else Event._from(d)

    def on_event(self, callback: Callable[[Event], None] | None) -> None:
        """Call `callback(event)` for every event (on the library's worker thread); None removes it. Events
        still go to the iterator as well."""
        if callback is None:
            self._h.set_callback(None)
        else:
            self._h.set_callback(lambda d: callback(Event._from(d)))

    # ------------------------------------------------------------------ waiting
    def wait_state(self, states: set[str], timeout: float | None = None) -> bool:
        """Wait until the device state is one of `states` (names, e.g. {"IDLE"}); False on timeout."""
        bits = _state_bits()
        mask = sum(1 << bits[s] for s in states)
        return self._slices(timeout, lambda ms: bool(self._h.wait_state(mask, ms)))

    def _wait_not(self, states: set[str], timeout: float | None) -> None:
        others = set(_state_bits()) - states
        if not self.wait_state(others, timeout):
            raise DeviceError(f"controller still {'/'.join(sorted(states))} after {timeout} s")
        st = self.status()
        if st.state in ("FAULT", "ESTOP"):
            raise fault_error(int(st.raw["fault"]), st.state)

    @staticmethod
    def _slices(timeout: float | None, step: Callable[[int], Any]) -> Any:
        """Run step(ms) in slices of at most SLICE_MS until it returns something truthy or time is up.
        Returning to Python between slices lets a pending KeyboardInterrupt be raised."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = SLICE_MS if deadline is None else int(max(0.0, deadline - time.monotonic()) * 1000)
            r = step(min(SLICE_MS, left))
            if r:
                return r
            if deadline is not None and time.monotonic() >= deadline:
                return r


def config_key(key: int | str) -> int:
    """A configuration key from its number, its name ("QUEUE_LOW_MARK") or "axisA.FIELD"."""
    core = _core()
    if isinstance(key, int):
        return key
    k = key.strip()
    if k.lower().startswith("axis") and "." in k:
        axis_part, fld = k[4:].split(".", 1)
        for f in range(1, 13):
            info = core.config_key_info(0x1000 + 0x100 * int(axis_part) + f)
            if info and info["name"] == fld:
                return int(info["key"])
        raise InputError(f"unknown axis configuration field {fld!r}")
    if k.lower().startswith("0x") or k.isdigit():
        return int(k, 0)
    for cand in range(1, 0x100):
        info = core.config_key_info(cand)
        if info and info["name"].upper() == k.upper():
            return cand
    raise InputError(f"unknown configuration key {key!r}")
