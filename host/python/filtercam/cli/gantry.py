# SPDX-License-Identifier: MIT
"""`filtercam gantry ...`: set up, query and drive the gantry controller from the command line.

Safety rules every command follows (docs/gantry.md §4): commands that move arm the controller's watchdog and keep a
heartbeat, so the gantry stops by itself if this program dies; Ctrl-C or SIGTERM stops the motion with a controlled
deceleration and reports where it stopped (MotionGuard); a --timeout that runs out stops the motion too. `stop`,
`estop` and `status` reach a controller another program holds through the safety channel (PROTOCOL.md 1.2)."""
from __future__ import annotations

import json
import sys
from typing import Any, Callable

import click

from filtercam.errors import (
    DeviceBusyError,
    DeviceError,
    DeviceFaultError,
    DeviceRejectedError,
    FiltercamError,
    InputError,
    fault_error,
)

AXES = "xyzw"
WATCHDOG_MS = 1000   # moving sessions: the controller stops by itself 1 s after this program stops answering
HEARTBEAT_MS = 250   # a third of it, and then some (PROTOCOL.md §3)


class Ctx:
    """Options shared by the gantry subcommands."""

    def __init__(self, device: str | None, transport: str | None, as_json: bool, verbose: bool,
                 watchdog_ms: int | None) -> None:
        self.device, self.transport, self.as_json, self.verbose = device, transport, as_json, verbose
        self.watchdog_ms = watchdog_ms

    def choice(self) -> Any:
        from filtercam.transport_choice import choose

        return choose(self.transport, self.device)

    def open(self, moving: bool = False) -> Any:
        """A session; one that moves arms the watchdog — on a simulator only if --watchdog-ms was given, since
        the simulator's default fast clock races through virtual time while the host's heartbeat keeps wall time."""
        from filtercam.gantry import Gantry

        c = self.choice()
        g = Gantry.open(serial=c.serial, transport=c.transport, heartbeat_ms=HEARTBEAT_MS)
        ms = self.watchdog_ms if self.watchdog_ms is not None else (
            0 if "SIMULATED" in g.capabilities() else WATCHDOG_MS)
        if moving and ms:
            g.set_heartbeat(min(HEARTBEAT_MS, ms // 3), ms)
        return g

    def emit(self, data: Any, human: Callable[[], None]) -> None:
        if self.as_json:
            click.echo(json.dumps(data, indent=2, default=_jsonable))
        else:
            human()

    def say(self, line: str) -> None:
        if not self.as_json:
            click.echo(line, err=True)


def _jsonable(o: Any) -> Any:
    np = sys.modules.get("numpy")  # not imported: no array to convert (the gantry commands load numpy only for one)
    if np is not None and isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def _state_doc(state: str) -> str:
    from filtercam import _core

    return str(next(d for _v, n, d in _core.protocol_states() if n == state))


def friendly(e: DeviceRejectedError, verbose: bool) -> str:
    """A refusal in the user's terms: which axis, key or value, with its unit; the protocol fields with --verbose."""
    from filtercam.protocol_table import ERROR_FIELDS

    text = e.detail_message
    if e.name == "OUT_OF_TRAVEL":
        text = f"the target lies outside the soft limits: the nearest limit is {e.detail / 1000:g} mm " \
               "(see `filtercam gantry axis show`)"
    elif e.name == "AXIS_UNCONFIGURED":
        text = f"axis {AXES[e.detail] if 0 <= e.detail < 4 else e.detail} is not configured: run " \
               "`filtercam gantry axis configure` first"
    elif e.name == "UNKNOWN_KEY":
        text = f"the controller does not know configuration key 0x{e.detail:04X} (see `filtercam gantry config list`)"
    elif e.name == "BAD_STATE":
        text = f"{e.request} is not accepted while the controller is {e.state}: {_state_doc(e.state)}"
    elif e.name == "NOT_SUPPORTED" and e.request == "CONFIG_SAVE":
        text = "this controller has no persistent storage (the simulator needs `filtercam sim --flash FILE`): " \
               "the configuration stays in effect until it restarts"
    if verbose:
        fld, det = ERROR_FIELDS.get(e.code, ("", ""))
        text += f" [protocol: {e.request} → ERROR {e.name} ({e.code}), state {e.state}, field {e.field} " \
                f"({fld}), detail {e.detail} ({det})]"
    return text


def _run(ctx: Ctx, body: Callable[[Any], None], *, moving: bool = False) -> None:
    """Open, run, close. Moving commands run under MotionGuard (signals and timeouts stop the motion). A refusal
    while the device is faulted is reported as that fault with its remedy; other refusals in the user's terms."""
    from filtercam.motion_guard import MotionGuard

    try:
        with ctx.open(moving) as g:
            try:
                if moving:
                    with MotionGuard(g, say=ctx.say):
                        body(g)
                else:
                    body(g)
            except DeviceRejectedError as e:
                if e.state in ("FAULT", "ESTOP"):
                    st = g.status()
                    if int(st.raw["fault"]):
                        raise fault_error(int(st.raw["fault"]), st.state) from e
                    raise DeviceFaultError(f"controller in {st.state}: {_state_doc(st.state)}", fault=st.state,
                                           remedy="Run `filtercam gantry clear`, then `filtercam gantry home`") from e
                raise type(e)(friendly(e, ctx.verbose), code=e.code, name=e.name, remedy=e.remedy, request=e.request,
                              state=e.state, field=e.field, detail=e.detail) from e
    except FiltercamError as e:
        if ctx.as_json and not isinstance(e, DeviceBusyError):  # scripts get the protocol detail too
            click.echo(json.dumps({"error": str(e), "name": getattr(e, "name", ""), "code": getattr(e, "code", 0),
                                   **{k: getattr(e, k) for k in ("request", "state", "field", "detail")
                                      if hasattr(e, k)}}, indent=2))
        raise


def _axes(spec: str) -> list[int]:
    out = []
    for c in spec.lower().replace(",", ""):
        if c.isdigit() and int(c) < 4:
            out.append(int(c))
        elif c in AXES:
            out.append(AXES.index(c))
        else:
            raise InputError(f"bad axis {c!r}: use x, y, z (or 0, 1, 2)")
    return out


def _axis(spec: str) -> int:
    axes = _axes(spec)
    if len(axes) != 1:
        raise InputError(f"name one axis (x, y, z or 0, 1, 2), got {spec!r}")
    return axes[0]


@click.group("gantry")
@click.option("--device", metavar="SERIAL", default=None,
              help="Serial number of the controller (default: the only one).")
@click.option("--transport", default=None,
              help="usb, socket (the default simulator socket), socket:PATH, uart:PATH (tty or serial socket) or "
                   "sim (in-process). Default: "
                   "$FILTERCAM_TRANSPORT, the config file (~/.config/filtercam/config.toml), else the only one found.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output (errors too, with protocol detail).")
@click.option("-v", "--verbose", is_flag=True, help="Add the protocol's fields to error messages.")
@click.option("--watchdog-ms", type=click.IntRange(0, 60000), default=None,
              help="Watchdog armed while a command moves (default 1000 on hardware; off on a simulator unless given).")
@click.pass_context
def gantry(cc: click.Context, device: str | None, transport: str | None, as_json: bool, verbose: bool,
           watchdog_ms: int | None) -> None:
    """Set up, query and drive the gantry controller."""
    cc.obj = Ctx(device, transport, as_json, verbose, watchdog_ms)


@gantry.command("info")
@click.pass_obj
def info(ctx: Ctx) -> None:
    """Versions, serial number and capabilities."""
    def body(g: Any) -> None:
        ident = g.identity()
        data = {"serial": g.serial, "where": g.description, **ident, "capability_names": g.capabilities()}
        ctx.emit(data, lambda: click.echo(
            f"controller {g.serial} ({g.description})\n"
            f"  protocol {ident['proto_major']}.{ident['proto_minor']}, firmware "
            f"{ident['fw_major']}.{ident['fw_minor']}.{ident['fw_patch']} (build {ident['build_id']:08x})\n"
            f"  {ident['axis_count']} axes, queue {ident['queue_capacity']} moves\n"
            f"  capabilities: {', '.join(data['capability_names']) or 'none'}"))
    _run(ctx, body)


def _print_status(st: Any) -> None:
    click.echo(f"state {st.state}" + (f", fault {st.fault}" if st.fault != "NONE" else ""))
    for a, pos_um in enumerate(st.position_um[:3]):
        lim = st.limits[a]
        click.echo(f"  {AXES[a]}: {pos_um / 1000:10.3f} mm  {'homed' if st.homed[a] else 'not homed'}"
                   f"{'  moving' if st.moving[a] else ''}{'  MIN switch' if lim[0] else ''}"
                   f"{'  MAX switch' if lim[1] else ''}")
    click.echo(f"  queue {st.queue_depth}, watchdog {st.watchdog_ms or 'off'}"
               f"{' ms' if st.watchdog_ms else ''}, outputs 0x{st.outputs:02x}, inputs 0x{st.inputs:02x}")


def _status_dict(st: Any) -> dict[str, Any]:
    return {"state": st.state, "fault": st.fault, "homed": st.homed, "moving": st.moving,
            "position_mm": [v / 1000 for v in st.position_um], "limits": st.limits, "queue_depth": st.queue_depth,
            "watchdog_ms": st.watchdog_ms, "outputs": st.outputs, "inputs": st.inputs, "device_us": st.device_us}


def _safety(ctx: Ctx, act: Callable[[Any], None], done: str) -> None:
    """Through the safety channel: for a controller that another program holds (PROTOCOL.md 1.2)."""
    from filtercam.gantry import SafetyChannel

    c = ctx.choice()
    if c.transport.startswith("sim"):
        raise InputError("a private in-process simulator has no second client: use `filtercam sim` (socket)")
    with SafetyChannel.open(c.transport, c.serial) as s:
        act(s)
        st = s.status()
        ctx.say(f"(the controller is held by another program: sent through the safety channel, {s.description})")

        def human() -> None:
            click.echo(done)
            _print_status(st)
        ctx.emit({**_status_dict(st), "via": "safety channel"}, human)


def _or_safety(ctx: Ctx, body: Callable[[Any], None], act: Callable[[Any], None], done: str) -> None:
    """Run `body` in a session of our own; if another program holds the controller, `act` on the safety channel."""
    try:
        _run(ctx, body)
    except DeviceBusyError:
        _safety(ctx, act, done)


@gantry.command("status")
@click.pass_obj
def status(ctx: Ctx) -> None:
    """State, positions, switches and queue (also of a controller another program holds)."""
    _or_safety(ctx, lambda g: (lambda st: ctx.emit(_status_dict(st), lambda: _print_status(st)))(g.status()),
               lambda s: None, "status read through the safety channel")


@gantry.command("home")
@click.option("--axes", default=None, help="Axes to home, e.g. xy (default: all).")
@click.option("--timeout", type=click.FloatRange(min=0.1), default=120.0, show_default=True,
              help="Seconds to wait for homing; then the gantry is stopped.")
@click.pass_obj
def home(ctx: Ctx, axes: str | None, timeout: float) -> None:
    """Home the axes and wait until done, reporting each axis as it finishes."""
    def progress(ev: Any) -> None:
        ok = ev.fields["result"] == 0
        ctx.say(f"axis {AXES[ev.fields['axis']]} {'homed at' if ok else 'homing FAILED at'} "
                f"{ev.fields['position_um'] / 1000:.3f} mm")

    def body(g: Any) -> None:
        chosen = None if axes is None else _axes(axes)
        st = g.home(chosen, timeout=timeout, progress=progress)
        ctx.emit(_status_dict(st), lambda: _print_status(st))
    _run(ctx, body, moving=True)


def _report_done(ctx: Ctx, done: dict[str, Any], axes: list[int]) -> None:
    """The move's end; one stopped short of its target (a STOP from another program or the safety channel) is an
    error, so that a script never takes the head to be at the target."""
    from filtercam.protocol_table import MoveResult

    pos = [v / 1000 for v in done["position_um"]]
    where = ", ".join(f"{AXES[a]} = {pos[a]:.3f} mm" for a in sorted(axes))
    if done["result"] == MoveResult.STOPPED:
        raise DeviceError(f"the move was stopped before its target (a STOP from another program or the safety "
                          f"channel); the head is at rest at {where}", name="STOPPED")
    data = {"move_id": done["move_id"], "result": done["result"], "position_mm": pos}
    ctx.emit(data, lambda: click.echo("reached " + where))


@gantry.command("move", context_settings={"ignore_unknown_options": False})
@click.option("-x", type=float, default=None, help="Target x in mm (negative values: -x=-5 or -x -5).")
@click.option("-y", type=float, default=None, help="Target y in mm.")
@click.option("-z", type=float, default=None, help="Target z in mm.")
@click.option("--speed", type=float, default=0.0, help="Velocity cap in mm/s (0: the axis limit).")
@click.option("--trigger", "fire", is_flag=True, help="Fire the camera trigger after the move settled.")
@click.option("--width-us", type=int, default=1000, show_default=True, help="Trigger pulse width.")
@click.option("--timeout", type=click.FloatRange(min=0.0, min_open=True), default=300.0, show_default=True,
              help="Seconds to wait for the move; then the gantry is stopped and the position reported.")
@click.pass_obj
def move(ctx: Ctx, x: float | None, y: float | None, z: float | None, speed: float, fire: bool, width_us: int,
         timeout: float) -> None:
    """Move to an absolute position (mm) and wait until it settled."""
    targets = {a: v for a, v in enumerate((x, y, z)) if v is not None}
    if not targets:
        raise InputError("give at least one of -x, -y, -z")
    from filtercam import gantry_input as gi
    from filtercam.protocol_table import Move

    for a, v in targets.items():  # checked before anything is opened or sent
        gi.mm_to_um(v, f"-{AXES[a]}", gi.spec(Move, "target_um"))
    gi.mm_to_um(speed, "--speed", gi.spec(Move, "max_velocity_um_s"), zero_means="the axis limit")

    def body(g: Any) -> None:
        done = g.move(targets, max_velocity_mm_s=speed, trigger=fire, trigger_width_us=width_us, timeout=timeout)
        _report_done(ctx, done, list(targets))
    _run(ctx, body, moving=True)


@gantry.command("jog")
@click.option("-x", type=float, default=None, help="Distance along x in mm (+ or -).")
@click.option("-y", type=float, default=None, help="Distance along y in mm.")
@click.option("-z", type=float, default=None, help="Distance along z in mm.")
@click.option("--speed", type=float, default=5.0, show_default=True, help="Velocity cap in mm/s.")
@click.option("--timeout", type=click.FloatRange(min=0.0, min_open=True), default=120.0, show_default=True,
              help="Seconds to wait; then the gantry is stopped.")
@click.pass_obj
def jog(ctx: Ctx, x: float | None, y: float | None, z: float | None, speed: float, timeout: float) -> None:
    """Move by a distance from where the head is (slowly by default), within the soft limits."""
    deltas = {a: v for a, v in enumerate((x, y, z)) if v is not None}
    if not deltas:
        raise InputError("give at least one of -x, -y, -z (a distance in mm)")

    def body(g: Any) -> None:
        done = g.jog(deltas, max_velocity_mm_s=speed, timeout=timeout)
        _report_done(ctx, done, list(deltas))
    _run(ctx, body, moving=True)


def _simple(name: str, doc: str, call: Callable[[Any], None], done: str) -> None:
    @gantry.command(name, help=doc)
    @click.pass_obj
    def cmd(ctx: Ctx) -> None:
        def body(g: Any) -> None:
            call(g)
            ctx.emit({"ok": True}, lambda: click.echo(done))

        _run(ctx, body)


def _stopper(name: str, doc: str, done: str) -> None:
    @gantry.command(name, help=doc + " Works while another program holds the controller (safety channel).")
    @click.pass_obj
    def cmd(ctx: Ctx) -> None:
        def body(g: Any) -> None:
            getattr(g, name)()
            ctx.emit({"ok": True}, lambda: click.echo(done))
        _or_safety(ctx, body, lambda s: getattr(s, name)(), done)


_stopper("stop", "Decelerate to rest and flush the queue (positions stay valid).", "stopped")
_stopper("estop", "Emergency stop: outputs off, positions lost (then clear, home).",
         "emergency stop: run `filtercam gantry clear` and `home` when safe")
_simple("clear", "Clear a fault or e-stop once its cause is gone.", lambda g: g.clear_fault(),
        "fault cleared: home again before moving")


@gantry.command("trigger")
@click.option("--width-us", type=int, default=1000, show_default=True, help="Pulse width.")
@click.option("--count", type=int, default=1, show_default=True, help="Number of pulses (exposure bracket).")
@click.option("--interval-us", type=int, default=0, show_default=True, help="Rising edge to rising edge.")
@click.pass_obj
def trigger(ctx: Ctx, width_us: int, count: int, interval_us: int) -> None:
    """Fire the camera trigger now and report each pulse's time."""
    def body(g: Any) -> None:
        g.trigger(width_us=width_us, count=count, interval_us=interval_us)
        fired = []
        for ev in g.events(timeout=2.0 + count * max(interval_us, width_us) / 1e6):
            if ev.name == "TRIGGER_FIRED":
                fired.append({"index": ev.fields["index"], "device_us": ev.device_us, "host_us": ev.host_us,
                              "host_bound_us": ev.host_bound_us})
                if len(fired) == count:
                    break
        def human() -> None:
            for p in fired:
                host = f", host {p['host_us']} us ± {p['host_bound_us']:.0f}" if p["host_us"] is not None else ""
                click.echo(f"pulse {p['index']}: device {p['device_us']} us{host}")
            if not fired:
                click.echo("trigger sent (no TRIGGER_FIRED event seen)")

        ctx.emit({"pulses": fired}, human)
    _run(ctx, body)


# ---------------------------------------------------------------- axes
@gantry.group("axis")
def axis() -> None:
    """Set up and show the mechanics of an axis."""


@axis.command("configure")
@click.argument("name")
@click.option("--steps-per-mm", type=float, required=True, help="Motor (micro)steps per millimetre.")
@click.option("--travel", required=True, metavar="MIN:MAX", help="Soft limits in mm, e.g. 1:299.")
@click.option("--max-speed", type=float, required=True, help="Velocity limit in mm/s.")
@click.option("--max-accel", type=float, required=True, help="Acceleration limit in mm/s^2.")
@click.option("--home-fast", type=float, default=20.0, show_default=True, help="Homing seek speed in mm/s.")
@click.option("--home-slow", type=float, default=2.0, show_default=True, help="Homing touch speed in mm/s.")
@click.option("--home-backoff", type=float, default=2.0, show_default=True, help="Back-off from the switch, mm.")
@click.option("--home-position", type=float, default=0.0, show_default=True, help="Coordinate of the switch, mm.")
@click.option("--home-to-max", is_flag=True, help="Home toward the max end (default: min).")
@click.option("--no-limit-switches", is_flag=True,
              help="No switches fitted: HOME then declares the current position to be --home-position.")
@click.option("--invert", is_flag=True, help="Invert the direction output.")
@click.option("--backlash", type=float, default=0.0, show_default=True, help="One-sided approach overshoot, mm.")
@click.option("--settle-us", type=int, default=0, show_default=True, help="Wait after each move, µs.")
@click.option("--save", is_flag=True, help="Also persist the configuration (CONFIG_SAVE).")
@click.pass_obj
def axis_configure(ctx: Ctx, name: str, steps_per_mm: float, travel: str, max_speed: float, max_accel: float,
                   home_fast: float, home_slow: float, home_backoff: float, home_position: float, home_to_max: bool,
                   no_limit_switches: bool, invert: bool, backlash: float, settle_us: int, save: bool) -> None:
    """Configure axis NAME (x, y, z): every value is checked against its range before anything is sent."""
    from filtercam.gantry import axis_fields

    a = _axis(name)
    try:
        lo, hi = (float(v) for v in travel.split(":"))
    except ValueError:
        raise InputError(f"--travel takes MIN:MAX in mm, e.g. 1:299, got {travel!r}") from None
    flags = (1 if invert else 0) | (2 if home_to_max else 0) | (0 if no_limit_switches else 8)
    kw: dict[str, Any] = dict(
        steps_per_mm=steps_per_mm, travel_mm=(lo, hi), max_velocity_mm_s=max_speed, max_accel_mm_s2=max_accel,
        home_fast_mm_s=home_fast, home_slow_mm_s=home_slow, home_backoff_mm=home_backoff,
              home_position_mm=home_position, backlash_mm=backlash, settle_us=settle_us, flags=flags)
    axis_fields(a, **kw)  # all checks, before the controller is opened

    def body(g: Any) -> None:
        g.configure_axis(a, **kw)
        if save:
            g.config_save()
        cfg = g.axis_config(a)
        ctx.emit(cfg, lambda: click.echo(f"axis {AXES[a]} configured{' and saved' if save else ''}: "
                                         f"travel {lo:g} … {hi:g} mm, {max_speed:g} mm/s, {max_accel:g} mm/s^2; "
                                         "home it before moving"))
    _run(ctx, body)


@axis.command("show")
@click.argument("name", required=False)
@click.pass_obj
def axis_show(ctx: Ctx, name: str | None) -> None:
    """Show the configuration of axis NAME (default: every axis)."""
    def body(g: Any) -> None:
        axes = [_axis(name)] if name else list(range(int(g.identity()["axis_count"])))
        cfgs = {AXES[a]: g.axis_config(a) for a in axes}

        def human() -> None:
            for n, c in cfgs.items():
                if c is None:
                    click.echo(f"axis {n}: not configured")
                    continue
                click.echo(f"axis {n}: {c['steps_per_mm']:g} steps/mm, travel {c['travel_min_mm']:g} … "
                           f"{c['travel_max_mm']:g} mm, {c['max_velocity_mm_s']:g} mm/s, "
                           f"{c['max_accel_mm_s2']:g} mm/s^2, homing {c['home_fast_mm_s']:g}/{c['home_slow_mm_s']:g} "
                           f"mm/s back-off {c['home_backoff_mm']:g} mm at {c['home_position_mm']:g} mm, "
                           f"flags 0x{c['flags']:x}")
        ctx.emit(cfgs, human)
    _run(ctx, body)


# ---------------------------------------------------------------- auxiliary outputs and inputs
AUX_OUTPUTS = {"light": 0x01, "slide": 0x02, "aux2": 0x04, "aux3": 0x08}
AUX_INPUTS = {"interlock closed": 0x01, "e-stop pressed": 0x02, "aux in 2": 0x04, "aux in 3": 0x08}


def _aux_report(ctx: Ctx, r: dict[str, int]) -> None:
    outs = {n: bool(r["outputs"] & b) for n, b in AUX_OUTPUTS.items()}
    ins = {n: bool(r["inputs"] & b) for n, b in AUX_INPUTS.items()}
    ctx.emit({"outputs": outs, "inputs": ins}, lambda: click.echo(
        "outputs: " + ", ".join(f"{n} {'on' if v else 'off'}" for n, v in outs.items()) + "\ninputs:  "
        + ", ".join(f"{n}: {'yes' if v else 'no'}" for n, v in ins.items())))


@gantry.group("aux")
def aux() -> None:
    """Auxiliary outputs (light-source power, filter slide) and inputs (interlock, e-stop button)."""


@aux.command("show")
@click.pass_obj
def aux_show(ctx: Ctx) -> None:
    """Levels of the auxiliary outputs and inputs."""
    _run(ctx, lambda g: _aux_report(ctx, g.get_aux()))


@aux.command("set")
@click.argument("output", type=click.Choice(list(AUX_OUTPUTS)))
@click.argument("level", type=click.Choice(["on", "off", "in", "out"]))
@click.pass_obj
def aux_set(ctx: Ctx, output: str, level: str) -> None:
    """Switch OUTPUT on or off (the filter slide: in = filter in the beam, out)."""
    bit = AUX_OUTPUTS[output]
    _run(ctx, lambda g: _aux_report(ctx, g.set_aux(bit, bit if level in ("on", "in") else 0)))


# ---------------------------------------------------------------- configuration
@gantry.group("config")
def config() -> None:
    """List, read, write and save the controller's configuration."""


@config.command("list")
@click.pass_obj
def config_list(ctx: Ctx) -> None:
    """Every key with its value, unit, range and default (axis keys of the configured axes)."""
    def body(g: Any) -> None:
        rows = g.config_list()

        def human() -> None:
            for r in rows:
                click.echo(f"{r['name']:<28} {r['value']:>11} {r['unit']:<16} {r['min']} … {r['max']}, "
                           f"default {r['default']}")
        ctx.emit(rows, human)
    _run(ctx, body)


@config.command("get")
@click.argument("key")
@click.pass_obj
def config_get(ctx: Ctx, key: str) -> None:
    """Read KEY (a name such as QUEUE_LOW_MARK, axis0.steps_per_mm_milli, or a number)."""
    from filtercam.gantry import config_key

    k = config_key(key)
    _run(ctx, lambda g: (lambda v: ctx.emit({"key": k, "value": v}, lambda: click.echo(f"{key} = {v}")))(
        g.config_read(k)))


@config.command("set", context_settings={"ignore_unknown_options": True})
@click.argument("key")
@click.argument("value")
@click.pass_obj
def config_set(ctx: Ctx, key: str, value: str) -> None:
    """Write KEY = VALUE in RAM (use `config save` to keep it); VALUE is checked against the key's unit and range."""
    from filtercam import _core
    from filtercam import gantry_input as gi
    from filtercam.gantry import config_key

    k = config_key(key)
    info = _core.config_key_info(k)
    if info is None:
        raise InputError(f"unknown configuration key {key!r} (see `filtercam gantry config list`)")
    v = gi.config_value(key, value, dict(info))  # before anything is opened
    _run(ctx, lambda g: (lambda r: ctx.emit({"key": k, "value": r}, lambda: click.echo(
        f"{key} = {r} {info['unit'] if info['unit'] != '-' else ''}".rstrip())))(g.config_write(k, v)))


@config.command("save")
@click.pass_obj
def config_save(ctx: Ctx) -> None:
    """Persist the configuration to flash."""
    def body(g: Any) -> None:
        g.config_save()
        ctx.emit({"ok": True}, lambda: click.echo("configuration saved"))

    _run(ctx, body)
