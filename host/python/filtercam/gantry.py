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

import dataclasses
import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Mapping, Sequence, TypeVar

if TYPE_CHECKING:  # numpy is imported where an array is made: a CLI that only moves need not load it
    import numpy as np
    import numpy.typing as npt

from filtercam import gantry_input as gi
from filtercam.errors import DeviceError, FiltercamError, InputError, fault_error
from filtercam.protocol_table import (
    PROTO_MAJOR,
    PROTO_MINOR,
    ClearFault,
    ClockQuery,
    ConfigKey,
    ConfigRead,
    ConfigSave,
    ConfigureAxis,
    ConfigWrite,
    Detach,
    Estop,
    FaultCode,
    FieldSpec,
    GetAux,
    GetStatus,
    Heartbeat,
    Home,
    Identify,
    Message,
    Move,
    MoveFlag,
    MoveResult,
    Reboot,
    SetAux,
    State,
    Stop,
    Trigger,
    config_axis_key,
)

SLICE_MS = 100  # longest uninterruptible wait inside a blocking Python call
MAX_AXES = 4
NO_MOVE = 0xFFFF  # STATUS_RSP.current_move_id when no move runs (one above the largest MOVE.move_id)
AXIS_FIELDS = range(1, len(ConfigureAxis.FIELDS))  # CONFIGURE_AXIS fields that are configuration keys (not `axis`)
_T = TypeVar("_T")


def _core() -> Any:
    from filtercam import _core as core

    return core


def _state_bits() -> dict[str, int]:
    return {s.name: int(s) for s in State}


def _field_index(message: type[Message], name: str) -> int:
    """Index of field `name` in `message`'s wire order (for CONFIGURE_AXIS: its configuration key's field part)."""
    return next(i for i, f in enumerate(message.FIELDS) if f.name == name)


def _name(enum_type: type[State] | type[FaultCode], value: int) -> str:
    """The table name of a state or fault value (the number as text if the table does not know it)."""
    try:
        return enum_type(value).name
    except ValueError:
        return str(value)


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
    position_um: tuple[int, ...]  # exact, in the controller's units
    inputs: int
    outputs: int
    queue_depth: int
    watchdog_ms: int
    current_move_id: int | None
    device_us: int
    raw: dict[str, Any] = field(repr=False)

    @staticmethod
    def _from(d: Mapping[str, Any]) -> "Status":
        return Status(
            state=_name(State, d["state"]),
            fault=_name(FaultCode, d["fault"]),
            homed=tuple(bool(d["homed_mask"] >> a & 1) for a in range(MAX_AXES)),
            moving=tuple(bool(d["moving_mask"] >> a & 1) for a in range(MAX_AXES)),
            limits=tuple((bool(d["limit_mask"] >> 2 * a & 1), bool(d["limit_mask"] >> (2 * a + 1) & 1))
                         for a in range(MAX_AXES)),
            position_um=tuple(int(v) for v in d["position_um"]),
            inputs=int(d["inputs"]), outputs=int(d["outputs"]), queue_depth=int(d["queue_depth"]),
            watchdog_ms=int(d["watchdog_ms"]),
            current_move_id=None if d["current_move_id"] == NO_MOVE else int(d["current_move_id"]),
            device_us=int(d["time_us"]), raw=dict(d))

    @property
    def position_mm(self) -> npt.NDArray[np.float64]:
        """The position per axis in mm (an array)."""
        import numpy as np

        return np.asarray(self.position_um, dtype=np.float64) / 1000.0


class Gantry:
    """One session with a gantry controller. Open with :meth:`Gantry.open`; use as a context manager.

    Thread-safety: every method may be called from any thread; callbacks registered with :meth:`on_event`
    run on the library's worker thread.
    """

    def __init__(self, handle: Any, watchdog_armed: bool = False) -> None:
        self._h = handle
        self._watchdog_armed = watchdog_armed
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
        heartbeat (None: leave it as configured on the device); a clean :meth:`close` disarms it again
        (HEARTBEAT 0), so only a program that dies leaves it to expire."""
        if transport not in ("usb", "sim", "sim:realtime") and not transport.startswith(("socket:", "uart:")):
            raise InputError(f"unknown transport {transport!r}: use usb, socket:PATH, uart:PATH or sim")
        handle = _core().GantryHandle(transport, serial, heartbeat_ms, -1 if watchdog_ms is None else watchdog_ms,
                                      clock_sync_ms, queue_len)
        return cls(handle, watchdog_armed=bool(watchdog_ms))

    def close(self) -> None:
        """End the session (idempotent); disarm the watchdog this session armed."""
        if self._watchdog_armed:
            self._watchdog_armed = False
            try:
                self._h.set_heartbeat(0, 0)
            except (FiltercamError, ValueError):
                pass  # gone or closed already: nothing left to disarm here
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
        """Change the keep-alive (interval 0 stops it, so an armed device watchdog will expire). A watchdog armed
        here is disarmed by a clean :meth:`close`."""
        self._h.set_heartbeat(interval_ms, -1 if watchdog_ms is None else watchdog_ms)
        if watchdog_ms is not None:
            self._watchdog_armed = watchdog_ms > 0

    def wait_connected(self, timeout: float | None = None) -> bool:
        """Wait until the session is re-established after a replug; False on timeout."""
        return self._slices(timeout, lambda ms: bool(self._h.wait_connected(ms)))

    # ------------------------------------------------------------------ commands (one per protocol request)
    def _req(self, request: Message) -> dict[str, Any]:
        """Send one request (a generated message dataclass); the response's fields."""
        return dict(self._h.request(request.NAME.lower(), dataclasses.asdict(request)))

    def identify(self) -> dict[str, Any]:
        """IDENTIFY again (new device session; re-checks the protocol version)."""
        self._req(Identify(host_major=PROTO_MAJOR, host_minor=PROTO_MINOR))
        return self.identity()

    def status(self) -> Status:
        """GET_STATUS."""
        return Status._from(self._req(GetStatus()))

    def configure_axis(self, axis: int, *, steps_per_mm: float, travel_mm: tuple[float, float],
                       max_velocity_mm_s: float, max_accel_mm_s2: float, home_fast_mm_s: float,
                       home_slow_mm_s: float, home_backoff_mm: float = 2.0, home_position_mm: float = 0.0,
                       backlash_mm: float = 0.0, settle_us: int = 0, flags: int = 0) -> None:
        """CONFIGURE_AXIS: the mechanics of one axis (RAM; :meth:`config_save` persists). Every value is checked
        against its protocol range (name, range and unit in the error) before anything is sent."""
        self._req(ConfigureAxis(**axis_fields(axis, steps_per_mm=steps_per_mm, travel_mm=travel_mm,
                                                  max_velocity_mm_s=max_velocity_mm_s,
                                                  max_accel_mm_s2=max_accel_mm_s2, home_fast_mm_s=home_fast_mm_s,
                                                  home_slow_mm_s=home_slow_mm_s, home_backoff_mm=home_backoff_mm,
                                                  home_position_mm=home_position_mm, backlash_mm=backlash_mm,
                                                  settle_us=settle_us, flags=flags)))

    def axis_config(self, axis: int) -> dict[str, Any] | None:
        """The axis's configuration as the device holds it (mm and mm/s), None if it was never configured."""
        gi.integer(axis, "axis", gi.spec(ConfigureAxis, "axis"))
        raw = {ConfigureAxis.FIELDS[i].name: self.config_read(config_axis_key(axis, i)) for i in AXIS_FIELDS}
        if raw["steps_per_mm_milli"] == 0:
            return None
        out: dict[str, Any] = {"axis": axis, "flags": raw["flags"], "steps_per_mm": raw["steps_per_mm_milli"] / 1000,
                               "settle_us": raw["settle_us"]}
        for name, v in raw.items():
            if name.endswith(("_um", "_um_s", "_um_s2")):
                out[name.replace("_um", "_mm")] = v / 1000.0
        return out

    def config_list(self) -> list[dict[str, Any]]:
        """Every device key and the keys of the configured axes: name, value, unit, range, default."""
        core = _core()
        ident = self.identity()
        keys: list[tuple[int | None, int]] = [(None, int(k)) for k in ConfigKey]
        steps = _field_index(ConfigureAxis, "steps_per_mm_milli")
        for axis in range(int(ident["axis_count"])):
            if self.config_read(config_axis_key(axis, steps)):  # 0 until the axis is configured
                keys += [(axis, config_axis_key(axis, f)) for f in AXIS_FIELDS]
        rows = []
        for owner, k in keys:
            info = dict(core.config_key_info(k))
            name = info["name"] if owner is None else f"axis{owner}.{info['name']}"
            rows.append({"key": k, "name": name, "value": self.config_read(k), "unit": info["unit"],
                         "min": info["min"], "max": info["max"], "default": info["default"], "doc": info["doc"]})
        return rows

    def home(self, axes: Sequence[int] | None = None, *, wait: bool = True, timeout: float | None = 120.0,
             progress: Callable[[Event], None] | None = None) -> Status:
        """HOME the given axes (None: all the controller has); with wait, until homing ends, calling
        `progress(event)` with each HOMED event as an axis finishes. Raises DeviceFaultError if homing fails."""
        n = int(self.identity()["axis_count"]) if axes is None else 0
        chosen = list(range(n) if axes is None else axes)
        for a in chosen:
            gi.integer(a, "axis", gi.spec(ConfigureAxis, "axis"), hi=MAX_AXES - 1)
        self._req(Home(axis_mask=sum(1 << a for a in set(chosen))))
        if wait:
            deadline = None if timeout is None else time.monotonic() + timeout
            while self.status().state == State.HOMING.name:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise DeviceError(f"homing did not finish within {timeout} s")
                ev = self.next_event(min(0.25, left) if left is not None else 0.25)
                if ev is not None and ev.name == "HOMED" and progress is not None:
                    progress(ev)
            self._wait_not({State.HOMING.name}, 1.0)
        return self.status()

    def move(self, target_mm: Mapping[int, float] | Sequence[float], *, move_id: int | None = None,
             max_velocity_mm_s: float = 0.0, max_accel_mm_s2: float = 0.0, trigger: bool = False,
             trigger_width_us: int = 1000, trigger_count: int = 1, trigger_interval_us: int = 0,
             wait: bool = True, timeout: float | None = 300.0) -> dict[str, Any]:
        """MOVE to absolute targets (mm; a mapping axis -> mm, or a sequence for axes 0..n-1). Optionally fire
        the camera trigger after the move settled. With wait, returns the MOVE_DONE fields (result, position);
        else the MOVE_QUEUED fields. Raises DeviceFaultError if the move was aborted by a fault."""
        targets = dict(target_mm) if isinstance(target_mm, Mapping) else dict(enumerate(target_mm))
        if not targets or any(isinstance(a, bool) or not isinstance(a, int) or not 0 <= a < MAX_AXES
                              for a in targets):
            raise InputError(f"axes must be 0..{MAX_AXES - 1}")
        with self._lock:
            mid = next(self._move_ids) % NO_MOVE if move_id is None else move_id
        gi.integer(mid, "move_id", gi.spec(Move, "move_id"))
        um = [0] * MAX_AXES
        for a, mm in targets.items():
            um[a] = gi.mm_to_um(mm, f"target {AXIS_NAMES[a]}", gi.spec(Move, "target_um"))
        fields = trigger_fields(trigger, trigger_width_us, trigger_count, trigger_interval_us)
        q = self._req(Move(move_id=mid, axis_mask=sum(1 << a for a in targets),
                           flags=int(MoveFlag.TRIGGER) if trigger else 0, target_um=um,
                           max_velocity_um_s=gi.mm_to_um(max_velocity_mm_s, "speed", gi.spec(Move, "max_velocity_um_s"),
                                                         zero_means="the axis limit"),
                           max_accel_um_s2=gi.mm_to_um(max_accel_mm_s2, "acceleration",
                                                       gi.spec(Move, "max_accel_um_s2"), zero_means="the axis limit"),
                           **fields))
        if not wait:
            return {k: v for k, v in q.items() if k not in ("name", "seq")}
        done = self._slices(timeout, lambda ms: self._h.wait_move(mid, ms))
        if done is None:
            raise MoveTimeoutError(f"move {mid} did not finish within {timeout} s")
        if done["result"] == MoveResult.ABORTED:
            st = self.status()
            raise fault_error(int(st.raw["fault"]), st.state)
        return {k: v for k, v in done.items() if k not in ("name", "seq")}

    def stop(self) -> None:
        """STOP: decelerate, flush the queue (positions stay valid)."""
        self._req(Stop())

    def estop(self) -> None:
        """ESTOP: stop at once, outputs off, positions lost."""
        self._req(Estop())

    def clear_fault(self) -> None:
        """CLEAR_FAULT (raises CausePersistsError while the cause is present)."""
        self._req(ClearFault())

    def jog(self, delta_mm: Mapping[int, float], **move_args: Any) -> dict[str, Any]:
        """MOVE relative to the commanded position (mm per axis); the target is checked against the axis's
        soft limits here, so the error names the axis and its travel."""
        st = self.status()
        target = {}
        for a, d in delta_mm.items():
            gi.integer(a, "axis", gi.spec(ConfigureAxis, "axis"), hi=MAX_AXES - 1)
            cfg = self.axis_config(a)
            if cfg is None:
                raise InputError(f"axis {AXIS_NAMES[a]} is not configured: `filtercam gantry axis configure` first")
            t = st.position_um[a] / 1000 + gi.number(d, f"jog {AXIS_NAMES[a]}")
            lo, hi = cfg["travel_min_mm"], cfg["travel_max_mm"]
            if not lo <= t <= hi:
                raise InputError(f"jog {AXIS_NAMES[a]} {d:+g} mm from {st.position_um[a] / 1000:.3f} mm would end at "
                                 f"{t:.3f} mm, outside the travel {lo:g} … {hi:g} mm")
            target[a] = t
        return self.move(target, **move_args)

    def trigger(self, width_us: int = 1000, count: int = 1, interval_us: int = 0) -> None:
        """TRIGGER: fire the camera trigger now (count pulses)."""
        self._req(Trigger(width_us=gi.integer(width_us, "width_us", gi.spec(Trigger, "width_us")),
                          count=gi.integer(count, "count", gi.spec(Trigger, "count")),
                          interval_us=gi.integer(interval_us, "interval_us", gi.spec(Trigger, "interval_us"))))

    def set_aux(self, mask: int, value: int) -> dict[str, int]:
        """SET_AUX: outputs = (outputs & ~mask) | (value & mask); returns outputs and inputs."""
        r = self._req(SetAux(mask=gi.integer(mask, "mask", gi.spec(SetAux, "mask")),
                             value=gi.integer(value, "value", gi.spec(SetAux, "value"))))
        return {"outputs": int(r["outputs"]), "inputs": int(r["inputs"])}

    def get_aux(self) -> dict[str, int]:
        """GET_AUX: auxiliary outputs and inputs."""
        r = self._req(GetAux())
        return {"outputs": int(r["outputs"]), "inputs": int(r["inputs"])}

    def heartbeat(self, timeout_ms: int) -> None:
        """HEARTBEAT with a watchdog timeout (normally automatic; see set_heartbeat)."""
        self._req(Heartbeat(timeout_ms=timeout_ms))

    def config_read(self, key: int | str) -> int:
        """CONFIG_READ a key (number or name, e.g. "QUEUE_LOW_MARK" or "axis0.steps_per_mm_milli")."""
        return int(self._req(ConfigRead(key=config_key(key)))["value"])

    def config_write(self, key: int | str, value: int) -> int:
        """CONFIG_WRITE (RAM); returns the value now in effect. The value is checked against the key's range (and
        unit) first: nothing out of range, fractional or overflowing is sent."""
        k = config_key(key)
        info = _core().config_key_info(k)
        if info is None:
            raise InputError(f"unknown configuration key {key!r} (see `filtercam gantry config list`)")
        v = gi.config_value(str(key), value, dict(info))
        return int(self._req(ConfigWrite(key=k, value=v))["value"])

    def config_save(self) -> None:
        """CONFIG_SAVE: persist the configuration to flash."""
        self._req(ConfigSave())

    def safety(self) -> SafetyChannel:
        """The safety channel of this session's in-process simulator (a second client in this process); for USB
        and the daemon open one with :meth:`SafetyChannel.open` (any process)."""
        return SafetyChannel(self._h.safety_send, self._h.safety_status, "in-process simulator (safety channel)")

    def sim_inject(self, spec: str) -> None:
        """In-process simulator only: apply a fault plan at once ("unplug", "power-loss", "drop=0.1", …; the syntax
        of fcsim_inject_spec, sim/include/fcsim/sim.h)."""
        self._h.sim_inject(spec)

    def clock_query(self) -> int:
        """CLOCK_QUERY: the device clock in µs since boot."""
        return int(self._req(ClockQuery())["time_us"])

    def reboot(self) -> None:
        """REBOOT the controller (the session reconnects; positions are lost)."""
        self._req(Reboot())  # its one allowed magic value is the dataclass default

    def detach(self) -> None:
        """DETACH into the DFU bootloader (for firmware updates)."""
        self._req(Detach())  # its one allowed magic value is the dataclass default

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
        if st.state in (State.FAULT.name, State.ESTOP.name):
            raise fault_error(int(st.raw["fault"]), st.state)

    @staticmethod
    def _slices(timeout: float | None, step: Callable[[int], _T]) -> _T:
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


AXIS_NAMES = "xyzw"


class MoveTimeoutError(DeviceError):
    """A move did not finish within the caller's timeout (the motion may still be running: see MotionGuard)."""


def trigger_fields(trigger: bool, width_us: int, count: int, interval_us: int) -> dict[str, int]:
    """The MOVE trigger fields, checked (all 0 without the trigger flag, PROTOCOL.md 4.3)."""
    if not trigger:
        return {"trigger_width_us": 0, "trigger_count": 0, "trigger_interval_us": 0}
    return {"trigger_width_us": gi.integer(width_us, "trigger width_us", gi.spec(Move, "trigger_width_us"), lo=1),
            "trigger_count": gi.integer(count, "trigger count", gi.spec(Move, "trigger_count"), lo=1),
            "trigger_interval_us": gi.integer(interval_us, "trigger interval_us", gi.spec(Move, "trigger_interval_us"))}


def axis_fields(axis: int, *, steps_per_mm: float, travel_mm: tuple[float, float], max_velocity_mm_s: float,
                max_accel_mm_s2: float, home_fast_mm_s: float, home_slow_mm_s: float, home_backoff_mm: float,
                home_position_mm: float, backlash_mm: float, settle_us: int, flags: int) -> dict[str, int]:
    """CONFIGURE_AXIS fields from millimetres, each checked against its protocol range."""
    def f(name: str) -> FieldSpec:
        return gi.spec(ConfigureAxis, name)

    if not isinstance(travel_mm, (tuple, list)) or len(travel_mm) != 2:
        raise InputError(f"travel must be (min, max) in mm, got {travel_mm!r}")
    spm = gi.number(steps_per_mm, "steps_per_mm")
    out = {"axis": gi.integer(axis, "axis", f("axis")), "flags": gi.integer(flags, "flags", f("flags")),
           "steps_per_mm_milli": gi.integer(round(spm * 1000), "steps_per_mm × 1000", f("steps_per_mm_milli")),
           "travel_min_um": gi.mm_to_um(travel_mm[0], "travel min", f("travel_min_um")),
           "travel_max_um": gi.mm_to_um(travel_mm[1], "travel max", f("travel_max_um")),
           "max_velocity_um_s": gi.mm_to_um(max_velocity_mm_s, "max velocity", f("max_velocity_um_s")),
           "max_accel_um_s2": gi.mm_to_um(max_accel_mm_s2, "max acceleration", f("max_accel_um_s2")),
           "home_fast_um_s": gi.mm_to_um(home_fast_mm_s, "homing fast speed", f("home_fast_um_s")),
           "home_slow_um_s": gi.mm_to_um(home_slow_mm_s, "homing slow speed", f("home_slow_um_s")),
           "home_backoff_um": gi.mm_to_um(home_backoff_mm, "homing back-off", f("home_backoff_um")),
           "home_position_um": gi.mm_to_um(home_position_mm, "home position", f("home_position_um")),
           "backlash_um": gi.mm_to_um(backlash_mm, "backlash", f("backlash_um")),
           "settle_us": gi.integer(settle_us, "settle_us", f("settle_us"))}
    if out["travel_max_um"] <= out["travel_min_um"]:
        raise InputError(f"travel max {travel_mm[1]:g} mm must be above travel min {travel_mm[0]:g} mm")
    if out["home_slow_um_s"] > out["home_fast_um_s"]:
        raise InputError(f"homing slow speed {home_slow_mm_s:g} mm/s must not exceed the fast one "
                         f"{home_fast_mm_s:g} mm/s")
    return out


class SafetyChannel:
    """STOP, ESTOP and the status of a controller another program may hold (PROTOCOL.md 1.2: vendor requests on
    endpoint 0, no claim). ``SafetyChannel.open("usb")`` or ``("socket:PATH")``; for an in-process simulator,
    ``Gantry.safety()``."""

    def __init__(self, send: Callable[[str], None], status: Callable[[], dict[str, Any]], describe: str,
                 close: Callable[[], None] = lambda: None) -> None:
        self._send, self._status, self.description, self._close = send, status, describe, close

    @classmethod
    def open(cls, transport: str = "usb", serial: str | None = None) -> "SafetyChannel":
        """The safety channel to the controller behind `transport` ("usb" or "socket:PATH")."""
        h = _core().SafetyHandle(transport, serial)
        return cls(h.send, h.status, str(h.describe), h.close)

    def stop(self) -> None:
        """STOP: decelerate to rest, flush the queue (positions stay valid)."""
        self._send("stop")

    def estop(self) -> None:
        """ESTOP: stop at once, outputs off, positions lost."""
        self._send("estop")

    def status(self) -> Status:
        """The controller's status as of its last main-loop pass."""
        return Status._from(self._status())

    def close(self) -> None:
        """Close the channel (idempotent)."""
        self._close()

    def __enter__(self) -> "SafetyChannel":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def config_key(key: int | str) -> int:
    """A configuration key from its number, its name ("QUEUE_LOW_MARK") or "axisA.FIELD"."""
    core = _core()
    if isinstance(key, int):
        return key
    k = key.strip()
    if k.lower().startswith("axis") and "." in k:
        axis_part, fld = k[4:].split(".", 1)
        for f in AXIS_FIELDS:
            info = core.config_key_info(config_axis_key(int(axis_part), f))
            if info and info["name"] == fld:
                return int(info["key"])
        raise InputError(f"unknown axis configuration field {fld!r}")
    if k.lower().startswith("0x") or k.isdigit():
        return int(k, 0)
    if k.upper() in ConfigKey.__members__:
        return int(ConfigKey[k.upper()])
    raise InputError(f"unknown configuration key {key!r}")
