# SPDX-License-Identifier: MIT
"""`filtercam camera calibrate URI --out NAME.exr`: dark frames with the light off, flat frames with it on, fitted
into a calibration (docs/hdr.md §5) stored as NAME.exr + NAME.json."""
from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Any, Callable, Optional

import click
import numpy as np

from filtercam.errors import InputError

LIGHTS = "gpio:CHIP:LINE[:low] (a relay on a host GPIO line), aux:MASK (the controller's auxiliary outputs, with " \
         "--gantry), manual (you switch it when asked), sim (the simulated camera's own LED; sim: cameras only)"


def _seconds(text: str, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{what} {text!r}: give seconds separated by commas, e.g. 0.001,0.25,1") from None
    if not values or any(not v > 0 for v in values):
        raise InputError(f"{what} {text!r}: every exposure must be a positive number of seconds")
    return values


def _line(text: str, what: str) -> tuple[str, str, bool]:
    parts = text.split(":")
    if len(parts) not in (2, 3) or not all(parts[:2]) or (len(parts) == 3 and parts[2] != "low"):
        raise InputError(f"{what} {text!r}: write CHIP:LINE or CHIP:LINE:low (chip path, name or label; line name)")
    return parts[0], parts[1], len(parts) == 3


def _manual(on: bool) -> None:
    click.prompt(f"Switch the light source {'ON' if on else 'OFF'}, then press Enter", default="",
                 show_default=False, err=True)


@click.command("calibrate")
@click.argument("uri")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Calibration file NAME.exr (NAME.json is written next to it).")
@click.option("--light", required=True, help=f"How the light is switched: {LIGHTS}.")
@click.option("--interlock", default=None, help="With --light gpio: the interlock input CHIP:LINE[:low].")
@click.option("--gantry", "gantry_transport", default=None, help="With --light aux: the controller transport.")
@click.option("--dark-exposures", default="0.001,0.25,1", show_default=True, help="Dark exposures, s.")
@click.option("--dark-frames", default=8, show_default=True, type=click.IntRange(2, 1000))
@click.option("--flat-exposures", required=True,
              help="Flat exposures, s, below saturation (e.g. 10 %, 30 %, 50 %, 80 % of it) of a uniform source.")
@click.option("--flat-frames", default=4, show_default=True, type=click.IntRange(2, 1000))
@click.option("--overexposed", default=None, type=float, help="Exposure that saturates every pixel, s "
              "(default: 10 x the longest flat).")
@click.option("--gain", default=1.0, show_default=True, type=float, help="Analogue gain (the calibration holds for it).")
@click.option("--size", default=None, help="WIDTHxHEIGHT (default: the largest).")
@click.option("--timeout", default=10.0, show_default=True, type=float, help="Seconds to wait for each frame.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def calibrate(uri: str, out: Path, light: str, interlock: Optional[str], gantry_transport: Optional[str],
              dark_exposures: str, dark_frames: int, flat_exposures: str, flat_frames: int,
              overexposed: Optional[float], gain: float, size: Optional[str], timeout: float, as_json: bool) -> None:
    """Calibrate a camera: black level, dark current, read noise, gain, flat field, saturation, defective pixels and a
    linearity check. The light is off again when this ends, also on failure or Ctrl-C."""
    from filtercam import _core

    if out.suffix.lower() != ".exr":
        raise InputError(f"{out}: a calibration is written as OpenEXR: use NAME.exr")
    if not out.parent.is_dir():
        raise InputError(f"output directory does not exist: {out.parent}")
    darks = _seconds(dark_exposures, "--dark-exposures")
    flats = _seconds(flat_exposures, "--flat-exposures")
    if len(set(darks)) < 2:
        raise InputError("--dark-exposures: at least two different exposures separate black level and dark current")
    width = height = 0
    if size:
        try:
            width, height = (int(v) for v in size.lower().split("x"))
        except ValueError:
            raise InputError(f"--size {size}: write WIDTHxHEIGHT, e.g. 1456x1088") from None
    switch: dict[str, Any] = {}
    gantry = None
    kind, _, arg = light.partition(":")
    if kind == "gpio":
        switch["gpio_relay"] = _line(arg, "--light gpio:")
        if interlock:
            switch["gpio_interlock"] = _line(interlock, "--interlock")
    elif kind == "aux":
        try:
            mask = int(arg, 0)
        except ValueError:
            raise InputError(f"--light {light}: write aux:MASK, e.g. aux:0x01") from None
        if not 0 < mask < 256 or gantry_transport is None:
            raise InputError("--light aux:MASK needs a mask of 1..255 and --gantry TRANSPORT")
        from filtercam.gantry import Gantry

        gantry = Gantry.open(transport=gantry_transport)
        switch.update(gantry_address=gantry._h.address, aux_mask=mask)
    elif light == "manual":
        manual: Callable[[bool], None] = _manual
        switch["light"] = manual
    elif light == "sim":
        switch["sim_light"] = True
    else:
        raise InputError(f"--light {light}: use one of {LIGHTS}")
    if interlock and kind != "gpio":
        raise InputError("--interlock goes with --light gpio:CHIP:LINE")
    over = overexposed if overexposed is not None else 10 * max(flats)
    try:
        cal, lin = _core.calibrate_camera(uri, width=width, height=height, dark_exposures=darks,
                                          dark_frames=dark_frames, flat_exposures=flats, flat_frames=flat_frames,
                                          overexposed=over, gain=gain, timeout_ms=int(timeout * 1000), **switch)
    finally:
        if gantry is not None:
            gantry.close()
    defects = np.asarray(cal.defect)
    summary = {
        "camera": uri,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "analogue_gain": gain,
        "dark_exposures_s": darks, "dark_frames": dark_frames,
        "flat_exposures_s": flats, "flat_frames": flat_frames, "overexposed_s": over,
        "linearity": {k: lin[k] for k in ("levels", "slope_dn_per_s", "max_rel_deviation")},
        "defects": {"hot": int(np.count_nonzero(defects & 1)), "dead": int(np.count_nonzero(defects & 2)),
                    "noisy": int(np.count_nonzero(defects & 4))},
    }
    cal.save(str(out), json.dumps(summary))
    result = {"file": str(out), "id": cal.id, "gain_dn_per_e": cal.gain, "read_noise_dn": cal.read_noise,
              "saturation_dn": cal.saturation, **summary}
    if as_json:
        click.echo(json.dumps(result, indent=2))
        return
    d = summary["defects"]
    click.echo(f"{out}: {cal.id}, {cal.width}x{cal.height}")
    click.echo(f"  gain {cal.gain:.4g} DN/e-, read noise {cal.read_noise:.3g} DN, saturation {cal.saturation:.0f} DN")
    click.echo(f"  linearity: {lin['max_rel_deviation'] * 100:.2f} % max deviation over {lin['levels']} levels")
    click.echo(f"  defects: {d['hot']} hot, {d['dead']} dead, {d['noisy']} noisy")
