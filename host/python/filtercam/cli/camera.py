# SPDX-License-Identifier: MIT
"""`filtercam camera list | info URI | capture URI`: find cameras, show what they offer, capture raw frames."""
from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import click
import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError

RAW_SUFFIXES = (".png", ".tif", ".tiff")
FLOAT_FORMAT = "FCF1"  # the simulator's noise-free irradiance (output=irradiance)


@click.group("camera")
def camera() -> None:
    """Cameras: V4L2 (v4l2:/dev/videoN), libcamera (libcamera:<id or index>) and the simulator (sim:?options)."""


@camera.command("list")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def list_cmd(as_json: bool) -> None:
    """List the cameras of every backend."""
    from filtercam.camera import list_cameras

    cams, note = list_cameras()
    if as_json:
        click.echo(json.dumps({"cameras": cams, "note": note}, indent=2))
        return
    for c in cams:
        click.echo(f"{c['uri']:<40} {c['name']}  ({c['driver']}{', ' + c['bus'] if c['bus'] else ''})")
    if note:
        click.echo(f"note: {note}", err=True)


@camera.command("info")
@click.argument("uri")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def info_cmd(uri: str, as_json: bool) -> None:
    """Show a camera's raw formats, sizes, exposure and gain ranges and trigger modes."""
    from filtercam.camera import Camera

    with Camera.open(uri) as cam:
        out: dict[str, Any] = {"camera": cam.describe(), "formats": cam.formats(), "ranges": cam.ranges()}
    if as_json:
        click.echo(json.dumps(out, indent=2))
        return
    d, r = out["camera"], out["ranges"]
    click.echo(f"{d['uri']}: {d['name']} ({d['backend']}, {d['driver']})")
    if not out["formats"]:
        click.echo("  no raw format: this camera cannot be used for measurements")
    for f in out["formats"]:
        (w0, w1, ws), (h0, h1, hs) = f["width"], f["height"]
        size = f"{w1}x{h1}" if (w0, h0) == (w1, h1) else f"{w0}..{w1} (step {ws}) x {h0}..{h1} (step {hs})"
        click.echo(f"  {f['name']:<6} {f['layout']:<5} {f['bits']:>2} bit  packing {f['packing']:<5} {size}")
    e0, e1, _ = r["exposure_us"]
    exposure = f"exposure {e0:g} .. {e1:g} us" if e1 > 0 else "no exposure control (free-run)"
    click.echo(f"  {exposure}, gain {r['gain'][0]:g} .. {r['gain'][1]:g}, "
               f"trigger {', '.join(r['trigger_modes'])}, up to {r['max_buffers']} buffers")


def _encode(array: npt.NDArray[Any], suffix: str, pages: list[npt.NDArray[Any]] | None = None) -> bytes:
    """16-bit PNG or TIFF bytes (TIFF: every page in one file)."""
    from PIL import Image

    images = [Image.fromarray(np.ascontiguousarray(a, dtype=np.uint16)) for a in (pages or [array])]
    buf = io.BytesIO()
    if suffix == ".png":
        images[0].save(buf, format="PNG")
    else:
        images[0].save(buf, format="TIFF", save_all=True, append_images=images[1:])
    return buf.getvalue()


def _raw_outputs(out: Path, frames: list[npt.NDArray[Any]]) -> list[tuple[Path, bytes]]:
    """The 16-bit files to write: a TIFF holds every frame; PNG gets one file per frame when there are several."""
    suffix = out.suffix.lower()
    if suffix != ".png":
        return [(out, _encode(frames[0], suffix, frames))]
    if len(frames) == 1:
        return [(out, _encode(frames[0], suffix))]
    return [(out.with_name(f"{out.stem}-{k:04d}{out.suffix}"), _encode(f, suffix)) for k, f in enumerate(frames)]


def _write_exr(out: Path, uri: str, frames: list[npt.NDArray[Any]], infos: list[dict[str, Any]]) -> None:
    """Float frames (the simulator's irradiance, W/m²) as one OpenEXR file, one FLOAT channel per frame."""
    from filtercam import exr

    channels: list[tuple[str, exr.ChannelType, npt.ArrayLike]] = [
        (f"E.{k:04d}", "float", f) for k, f in enumerate(frames)]
    attrs: list[exr.Attr] = [("filtercamCamera", "string", uri), ("filtercamUnits", "string", "W/m^2"),
             ("filtercamSequence", "int64vector", [int(i["sequence"]) for i in infos]),
             ("filtercamHeadMm", "doublevector", [float(v) for i in infos for v in i["head_mm"]])]
    exr.write(out, channels, attrs)


@camera.command("capture")
@click.argument("uri")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Output file: .png / .tif (16-bit raw) or .exr (float); a .json sidecar holds the metadata.")
@click.option("--frames", "count", default=1, show_default=True, type=click.IntRange(1, 10000))
@click.option("--exposure", "exposure_us", default=None, type=float,
              help="Exposure, µs (default: the camera's current one; a camera without an exposure control free-runs).")
@click.option("--gain", default=1.0, show_default=True, type=float, help="Linear analogue gain.")
@click.option("--format", "fmt", default=None, help="Raw format name (see `camera info`); default: the first.")
@click.option("--size", default=None, help="WIDTHxHEIGHT (default: the largest).")
@click.option("--trigger", default="free-run", show_default=True,
              type=click.Choice(["free-run", "external", "pulse-width"]))
@click.option("--gantry", "gantry_transport", default=None,
              help="Controller transport (usb, socket:PATH, sim): map frame times to its clock; in a trigger "
                   "mode it fires one pulse per frame (pulse width = exposure).")
@click.option("--buffers", default=4, show_default=True, type=click.IntRange(1, 64))
@click.option("--timeout", default=5.0, show_default=True, type=float, help="Seconds to wait for each frame.")
def capture_cmd(uri: str, out: Path, count: int, exposure_us: float | None, gain: float, fmt: str | None,
                size: str | None, trigger: str, gantry_transport: str | None, buffers: int, timeout: float) -> None:
    """Capture raw frames; nothing is written unless every frame arrived."""
    from filtercam.atomic import atomic_write_files
    from filtercam.camera import Camera

    width = height = 0
    if size:
        try:
            width, height = (int(v) for v in size.lower().split("x"))
        except ValueError:
            raise InputError(f"--size {size}: write WIDTHxHEIGHT, e.g. 1456x1088") from None
    if trigger != "free-run" and gantry_transport is None:
        raise InputError(f"--trigger {trigger} needs --gantry: the controller fires the trigger")
    if trigger != "free-run" and exposure_us is None:
        raise InputError(f"--trigger {trigger} needs --exposure: the width of the pulses the controller fires")
    if not out.parent.is_dir():
        raise InputError(f"output directory does not exist: {out.parent}")
    if out.suffix.lower() not in RAW_SUFFIXES + (".exr",):
        raise InputError(f"{out}: use .png, .tif or .tiff (16-bit raw) or .exr (float)")
    gantry = None
    if gantry_transport is not None:
        from filtercam.gantry import Gantry

        gantry = Gantry.open(transport=gantry_transport)
    try:
        with Camera.open(uri, gantry=gantry) as cam:
            applied = cam.configure(format=fmt, width=width, height=height, buffers=buffers, trigger=trigger,
                                    exposure_us=exposure_us, gain=gain)
            is_float = applied["format"] == FLOAT_FORMAT
            if is_float != (out.suffix.lower() == ".exr"):
                raise InputError(f"{out}: " + ("float frames (the simulator's irradiance) are written as OpenEXR: "
                                               "use .exr" if is_float else "raw frames are written as 16-bit PNG "
                                               "or TIFF: use .png, .tif or .tiff"))
            cam.start()
            arrays: list[npt.NDArray[Any]] = []
            infos: list[dict[str, Any]] = []
            for k in range(count):
                if gantry is not None and exposure_us is not None and trigger != "free-run":
                    gantry.trigger(width_us=int(round(exposure_us)), count=1)
                frame = next(cam.frames(1, timeout))
                arrays.append(frame.array.copy())
                infos.append(vars(frame.info))
                del frame  # give the buffer back to the driver
            stats = cam.stats()
    finally:
        if gantry is not None:
            gantry.close()
    sidecar_path = out.with_suffix(out.suffix + ".json")
    files = [] if is_float else _raw_outputs(out, arrays)
    sidecar: dict[str, Any] = {"camera": uri, "applied": applied, "stats": stats, "frames": infos,
               "files": [str(out)] if is_float else [str(p) for p, _ in files]}
    files.append((sidecar_path, json.dumps(sidecar, indent=2).encode()))
    if is_float:
        _write_exr(out, uri, arrays, infos)
    try:
        atomic_write_files(files)
    except BaseException:
        if is_float:
            out.unlink(missing_ok=True)
        raise
    lost = sum(int(i["dropped_before"]) for i in infos)
    renumbered = sum(bool(i["renumbered"]) for i in infos)
    click.echo(f"{count} frame(s) {applied['width']}x{applied['height']} {applied['format']} -> "
               f"{', '.join(sidecar['files'])} (+ metadata {sidecar_path.name})"
               + (f"; {lost} frame(s) dropped by the camera, listed in the metadata" if lost else "")
               + (f"; {renumbered} frame(s) renumbered: the driver repeated a sequence number" if renumbered else ""))


from filtercam.cli.camera_calibrate import calibrate  # noqa: E402  (it extends this group)

camera.add_command(calibrate)  # filtercam camera calibrate
