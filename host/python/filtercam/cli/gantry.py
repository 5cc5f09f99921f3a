# SPDX-License-Identifier: MIT
"""`filtercam gantry ...`: query and drive the gantry controller from the command line."""
from __future__ import annotations

import json
import os
from typing import Any, Callable

import click
import numpy as np

from filtercam.device_errors import DeviceFaultError, DeviceRejectedError, fault_error
from filtercam.errors import InputError

AXES = "xyzw"


class Ctx:
    """Options shared by the gantry subcommands."""

    def __init__(self, device: str | None, transport: str, as_json: bool) -> None:
        self.device, self.transport, self.as_json = device, transport, as_json

    def open(self) -> Any:
        from filtercam.gantry import Gantry

        spec = self.transport
        if spec == "socket":
            from filtercam.cli.sim import default_socket

            spec = "socket:" + default_socket()
        return Gantry.open(serial=self.device, transport=spec)

    def emit(self, data: Any, human: Callable[[], None]) -> None:
        if self.as_json:
            click.echo(json.dumps(data, indent=2, default=_jsonable))
        else:
            human()


def _core_states() -> list[tuple[int, str, str]]:
    from filtercam import _core

    return list(_core.protocol_states())


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def _run(ctx: Ctx, body: Callable[[Any], None]) -> None:
    """Open, run, close; a refusal while the device is faulted is reported as that fault with its remedy."""
    with ctx.open() as g:
        try:
            body(g)
        except DeviceRejectedError as e:
            if e.state in ("FAULT", "ESTOP"):
                st = g.status()
                if int(st.raw["fault"]):
                    raise fault_error(int(st.raw["fault"]), st.state) from e
                doc = next(d for _v, n, d in _core_states() if n == st.state)  # ESTOP by command: no fault code
                raise DeviceFaultError(f"controller in {st.state}: {doc}", fault=st.state,
                                       remedy="Run `filtercam gantry clear`, then `filtercam gantry home`") from e
            raise


def _axes(spec: str) -> list[int]:
    out = []
    for c in spec.lower().replace(",", ""):
        if c.isdigit():
            out.append(int(c))
        elif c in AXES:
            out.append(AXES.index(c))
        else:
            raise InputError(f"bad axis {c!r}: use x, y, z (or 0, 1, 2)")
    return out


@click.group("gantry")
@click.option("--device", metavar="SERIAL", default=None, help="Serial number of the controller (default: the first).")
@click.option("--transport", default=lambda: os.environ.get("FILTERCAM_TRANSPORT", "usb"), show_default="usb",
              help="usb, socket (the default simulator socket), socket:PATH, uart:PATH (tty or serial socket), or sim (in-process).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.pass_context
def gantry(cc: click.Context, device: str | None, transport: str, as_json: bool) -> None:
    """Query and drive the gantry controller."""
    cc.obj = Ctx(device, transport, as_json)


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
    for a, pos in enumerate(st.position_mm[:3]):
        lim = st.limits[a]
        click.echo(f"  {AXES[a]}: {pos:10.3f} mm  {'homed' if st.homed[a] else 'not homed'}"
                   f"{'  moving' if st.moving[a] else ''}{'  MIN switch' if lim[0] else ''}"
                   f"{'  MAX switch' if lim[1] else ''}")
    click.echo(f"  queue {st.queue_depth}, watchdog {st.watchdog_ms or 'off'}"
               f"{' ms' if st.watchdog_ms else ''}, outputs 0x{st.outputs:02x}, inputs 0x{st.inputs:02x}")


def _status_dict(st: Any) -> dict[str, Any]:
    return {"state": st.state, "fault": st.fault, "homed": st.homed, "moving": st.moving,
            "position_mm": st.position_mm, "limits": st.limits, "queue_depth": st.queue_depth,
            "watchdog_ms": st.watchdog_ms, "outputs": st.outputs, "inputs": st.inputs, "device_us": st.device_us}


@gantry.command("status")
@click.pass_obj
def status(ctx: Ctx) -> None:
    """State, positions, switches and queue."""
    _run(ctx, lambda g: (lambda st: ctx.emit(_status_dict(st), lambda: _print_status(st)))(g.status()))


@gantry.command("home")
@click.option("--axes", default=None, help="Axes to home, e.g. xy (default: all).")
@click.option("--timeout", default=120.0, show_default=True, help="Seconds to wait for homing.")
@click.pass_obj
def home(ctx: Ctx, axes: str | None, timeout: float) -> None:
    """Home the axes and wait until done."""
    def body(g: Any) -> None:
        st = g.home(None if axes is None else _axes(axes), timeout=timeout)
        ctx.emit(_status_dict(st), lambda: _print_status(st))
    _run(ctx, body)


@gantry.command("move")
@click.option("-x", type=float, default=None, help="Target x in mm.")
@click.option("-y", type=float, default=None, help="Target y in mm.")
@click.option("-z", type=float, default=None, help="Target z in mm.")
@click.option("--speed", type=float, default=0.0, help="Velocity cap in mm/s (0: the axis limit).")
@click.option("--trigger", "fire", is_flag=True, help="Fire the camera trigger after the move settled.")
@click.option("--width-us", type=int, default=1000, show_default=True, help="Trigger pulse width.")
@click.option("--timeout", default=300.0, show_default=True, help="Seconds to wait for the move.")
@click.pass_obj
def move(ctx: Ctx, x: float | None, y: float | None, z: float | None, speed: float, fire: bool, width_us: int,
         timeout: float) -> None:
    """Move to an absolute position (mm) and wait until it settled."""
    targets = {a: v for a, v in enumerate((x, y, z)) if v is not None}
    if not targets:
        raise InputError("give at least one of -x, -y, -z")

    def body(g: Any) -> None:
        done = g.move(targets, max_velocity_mm_s=speed, trigger=fire, trigger_width_us=width_us, timeout=timeout)
        pos = np.asarray(done["position_um"], dtype=float) / 1000.0
        data = {"move_id": done["move_id"], "result": done["result"], "position_mm": pos}
        ctx.emit(data, lambda: click.echo(
            "reached " + ", ".join(f"{AXES[a]} = {pos[a]:.3f} mm" for a in sorted(targets))))
    _run(ctx, body)


def _simple(name: str, doc: str, call: Callable[[Any], None], done: str) -> None:
    @gantry.command(name, help=doc)
    @click.pass_obj
    def cmd(ctx: Ctx) -> None:
        _run(ctx, lambda g: (call(g), ctx.emit({"ok": True}, lambda: click.echo(done))))


_simple("stop", "Decelerate to rest and flush the queue (positions stay valid).", lambda g: g.stop(), "stopped")
_simple("estop", "Emergency stop: outputs off, positions lost (then clear, home).", lambda g: g.estop(),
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
        ctx.emit({"pulses": fired}, lambda: [click.echo(
            f"pulse {p['index']}: device {p['device_us']} us"
            + (f", host {p['host_us']} us ± {p['host_bound_us']:.0f}" if p["host_us"] is not None else ""))
            for p in fired] or click.echo("trigger sent (no TRIGGER_FIRED event seen)"))
    _run(ctx, body)


@gantry.group("config")
def config() -> None:
    """Read, write and save the controller's configuration."""


@config.command("get")
@click.argument("key")
@click.pass_obj
def config_get(ctx: Ctx, key: str) -> None:
    """Read KEY (a name such as QUEUE_LOW_MARK, axis0.steps_per_mm_milli, or a number)."""
    from filtercam.gantry import config_key

    k = config_key(key)
    _run(ctx, lambda g: (lambda v: ctx.emit({"key": k, "value": v}, lambda: click.echo(f"{key} = {v}")))(
        g.config_read(k)))


@config.command("set")
@click.argument("key")
@click.argument("value", type=int)
@click.pass_obj
def config_set(ctx: Ctx, key: str, value: int) -> None:
    """Write KEY = VALUE in RAM (use `config save` to keep it)."""
    from filtercam.gantry import config_key

    k = config_key(key)
    _run(ctx, lambda g: (lambda v: ctx.emit({"key": k, "value": v}, lambda: click.echo(f"{key} = {v}")))(
        g.config_write(k, value)))


@config.command("save")
@click.pass_obj
def config_save(ctx: Ctx) -> None:
    """Persist the configuration to flash."""
    _run(ctx, lambda g: (g.config_save(), ctx.emit({"ok": True}, lambda: click.echo("configuration saved"))))
