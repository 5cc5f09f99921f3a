# SPDX-License-Identifier: MIT
"""`filtercam export far-field | rayfile | illuminance | luminance LIGHTFIELD …`: photometry out of a measured
light field (docs/photometry.md)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import click

from filtercam.cli.plan import parse_numbers
from filtercam.errors import InputError

LIGHTFIELD = click.argument("lightfield", type=click.Path(dir_okay=False, path_type=Path))
EFFICACY = click.option("--luminous-efficacy", "efficacy", type=float, default=None,
                        help="lm/W of the source's spectrum: converts a radiometric light field to photometric "
                             "units (candela, lumen, lux, cd/m²).")
THREADS = click.option("--threads", type=int, default=None, help="Worker threads (default: every CPU).")
Path_ = click.Path(dir_okay=False, path_type=Path)



def _angle(v: float | None) -> str:
    return "beyond the measured cone" if v is None else f"{v:.2f}°"

def _outputs(**paths: Path | None) -> dict[str, Path]:
    """The requested outputs; each folder must exist before anything is computed or written."""
    given = {k: p for k, p in paths.items() if p is not None}
    if not given:
        names = ", ".join("--" + k.replace("_", "-") for k in paths)
        raise InputError(f"nothing to write: give at least one of {names}")
    for p in given.values():
        folder = p.parent if str(p.parent) else Path(".")
        if not folder.is_dir():
            raise InputError(f"output folder does not exist: {folder}")
    return given


def _load(path: Path) -> Any:
    from filtercam.photometry.lightfield import load

    lf = load(path)
    lf.require_variance("the export")
    return lf


def _vec(text: str, what: str) -> tuple[float, float, float]:
    x, y, z = parse_numbers(text, what, 3)
    return (x, y, z)


def _pair(text: str, what: str, integer: bool = False) -> tuple[float, float]:
    a, b = parse_numbers(text, what, 2, "x")
    if integer and not (a == int(a) and b == int(b) and a >= 1 and b >= 1):
        raise InputError(f"{what}: expected two positive whole numbers like 512x512, got {text!r}")
    return a, b


@click.group()
def export() -> None:
    """Photometry out of a light field: far field, ray files, near-field images."""


@export.command("far-field")
@LIGHTFIELD
@click.option("--ies", type=Path_, default=None, help="Write IES LM-63-2019 (.ies).")
@click.option("--ldt", type=Path_, default=None, help="Write EULUMDAT (.ldt).")
@click.option("--polar", type=Path_, default=None, help="Polar candela plot of C0–C180 and C90–C270 (.png/.svg).")
@click.option("--json", "json_path", type=Path_, default=None, help="Summary (flux, angles, distance checks).")
@click.option("--c-step", type=float, default=15.0, show_default=True, help="Spacing of the C-planes, degrees.")
@click.option("--gamma-step", type=float, default=1.0, show_default=True, help="Spacing of γ, degrees.")
@click.option("--gamma-max", type=click.Choice(["90", "180"]), default="90", show_default=True,
              help="Last γ (90: the downward hemisphere S sees).")
@click.option("--symmetry", type=click.Choice(["none", "c0-c180", "c90-c270", "quadrant", "rotational"]),
              default="none", show_default=True, help="Average the planes this symmetry makes equal.")
@click.option("--test-id", default="filtercam light-field measurement", help="[TEST] / report number.")
@click.option("--manufacturer", default="unknown", help="[MANUFAC].")
@click.option("--luminaire", default="measured light source", help="[LUMINAIRE] / luminaire name.")
@EFFICACY
@THREADS
def far_field_cmd(lightfield: Path, ies: Path | None, ldt: Path | None, polar: Path | None, json_path: Path | None,
                  c_step: float, gamma_step: float, gamma_max: str, symmetry: Any, test_id: str, manufacturer: str,
                  luminaire: str, efficacy: float | None, threads: int | None) -> None:
    """Far field I(C, γ), flux, beam/field angles and the photometric distance; IES and EULUMDAT files."""
    from filtercam.atomic import atomic_write_text
    from filtercam.photometry import eulumdat, lm63, plots
    from filtercam.photometry.farfield import far_field, symmetrise
    from filtercam.photometry.formats import Provenance

    out = _outputs(ies=ies, ldt=ldt, polar=polar, json=json_path)
    lf = _load(lightfield)
    ff = far_field(lf, c_step, gamma_step, float(gamma_max), efficacy, threads)
    _, _, asymmetry = symmetrise(ff, symmetry)
    prov = Provenance(test_id=test_id, manufacturer=manufacturer, luminaire=luminaire)
    texts = {}  # everything is computed before the first file is written
    if "ies" in out:
        texts["ies"] = lm63.lm63_text(ff, symmetry, prov)
    if "ldt" in out:
        texts["ldt"] = eulumdat.eulumdat_text(ff, symmetry, prov)
    summary = {
        "flux": ff.flux, "flux_sigma": ff.flux_sigma, "flux_unit": ff.flux_unit, "grid_flux": ff.grid_flux(),
        "negative_flux": ff.negative_flux, "intensity_unit": ff.unit,
        "peak_intensity": float(max(ff.filled().max(), 0.0)), "gamma_covered_deg": ff.gamma_covered_deg,
        "luminous_centre_mm": ff.centre_mm, "luminous_size_mm": ff.luminous_size_mm,
        "photometric_distance_mm": ff.photometric_distance_mm, "far_field_holds_from_mm": ff.far_field_from_mm,
        "distance_checks": [{"distance_mm": c.distance_mm, "deviation": c.deviation} for c in ff.checks],
        "beams": [{"plane": b.plane, "beam_deg": b.beam_deg, "field_deg": b.field_deg} for b in ff.beams],
        "symmetry": symmetry, "asymmetry": asymmetry,
    }
    if "json" in out:
        texts["json"] = json.dumps(summary, indent=2) + "\n"
    for key, text in texts.items():
        atomic_write_text(out[key], text)
    if "polar" in out:
        plots.polar_candela(ff, out["polar"])
    sig = f" ± {ff.flux_sigma:.2g}" if ff.flux_sigma is not None else ""
    click.echo(f"flux through S {ff.flux:.6g}{sig} {ff.flux_unit} (grid {summary['grid_flux']:.6g}); "
               f"measured for γ ≤ {ff.gamma_covered_deg:.2f}°")
    for b in ff.beams:
        click.echo(f"{b.plane}: beam angle {_angle(b.beam_deg)}, field angle {_angle(b.field_deg)}")
    c = ff.centre_mm
    click.echo(f"luminous centre ({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}) mm, size {ff.luminous_size_mm:.2f} mm; "
               f"photometric distance (5x rule) {ff.photometric_distance_mm:.0f} mm")
    for chk in ff.checks:
        click.echo(f"  at {chk.distance_mm:8.1f} mm: I/D² deviates {100 * chk.deviation:+.2f} % from the near field")
    holds = ff.far_field_from_mm
    click.echo("far field within 1 % " + (f"from {holds:.0f} mm" if holds else "at none of the checked distances"))
    if symmetry != "none":
        click.echo(f"{symmetry} symmetry: planes deviate up to {100 * asymmetry:.2f} % of the peak from their mean")
    click.echo("wrote " + ", ".join(str(p) for p in out.values()))


@export.command("rayfile")
@LIGHTFIELD
@click.argument("out", type=Path_)
@click.option("--rays", "count", type=int, required=True, help="Number of rays to write (≥ 1).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the sampling.")
@click.option("--origin-z", type=float, default=0.0, show_default=True,
              help="Height (mm, ≥ 0) of the plane bounding the emitter's half-space on which the rays start.")
@THREADS
def rayfile_cmd(lightfield: Path, out: Path, count: int, seed: int, origin_z: float, threads: int | None) -> None:
    """IES TM-25 ray file importance-sampled from the light field (flux conserved)."""
    from filtercam.photometry import tm25

    _outputs(out=out)
    if count < 1:
        raise InputError(f"--rays must be at least 1, not {count}")
    lf = _load(lightfield)
    path, flux = tm25.export(out, lf, count, seed, origin_z, threads=threads)
    click.echo(f"wrote {count} rays carrying {flux:.6g} {lf.units()['flux']} to {path}")


def _image_outputs(img: Any, exr: Path | None, png: Path | None, title: str, extra: dict[str, Path]) -> list[Path]:
    from filtercam.photometry import images, plots

    written = []
    if exr is not None:
        written.append(images.write_exr(exr, img))
    if png is not None:
        written.append(plots.false_colour(img, png, title))
    if "isolux" in extra:
        written.append(plots.isolux(img, extra["isolux"]))
    return written


@export.command("illuminance")
@LIGHTFIELD
@click.option("--centre", required=True, help="Centre of the plane X,Y,Z (mm, below S: Z < 0).")
@click.option("--normal", default="0,0,1", show_default=True, help="Normal of the receiving face.")
@click.option("--u-axis", default="1,0,0", show_default=True, help="In-plane direction of the image columns.")
@click.option("--size", required=True, help="Extent WIDTHxHEIGHT (mm).")
@click.option("--resolution", default="256x256", show_default=True, help="Pixels NUxNV.")
@click.option("--oversample", type=int, default=None, help="Sub-samples per position step (default: automatic).")
@click.option("--exr", type=Path_, default=None, help="Illuminance and its σ as OpenEXR.")
@click.option("--png", type=Path_, default=None, help="False-colour image with scales (.png/.svg).")
@click.option("--isolux", type=Path_, default=None, help="Isolux diagram (.png/.svg).")
@EFFICACY
@THREADS
def illuminance_cmd(lightfield: Path, centre: str, normal: str, u_axis: str, size: str, resolution: str,
                    oversample: int | None, exr: Path | None, png: Path | None, isolux: Path | None,
                    efficacy: float | None, threads: int | None) -> None:
    """Near-field illuminance on a plane, with its uncertainty."""
    from filtercam.photometry.nearfield import Plane, illuminance

    out = _outputs(exr=exr, png=png, isolux=isolux)
    w, h = _pair(size, "--size")
    nu, nv = _pair(resolution, "--resolution", integer=True)
    if oversample is not None and not 1 <= oversample <= 64:
        raise InputError(f"--oversample must be within 1..64, not {oversample}")
    plane = Plane(_vec(centre, "--centre"), _vec(normal, "--normal"), _vec(u_axis, "--u-axis"), w, h, int(nu),
                  int(nv))
    lf = _load(lightfield)
    img = illuminance(lf, plane, oversample, efficacy, threads)
    written = _image_outputs(img, exr, png, f"illuminance on the plane at {centre} mm",
                             {k: v for k, v in out.items() if k == "isolux"})
    click.echo(f"illuminance {img.values.min():.4g} .. {img.values.max():.4g} {img.unit}; wrote "
               + ", ".join(map(str, written)))


@export.command("luminance")
@LIGHTFIELD
@click.option("--position", required=True, help="Pinhole X,Y,Z (mm, below S: Z < 0).")
@click.option("--look-at", required=True, help="Point X,Y,Z the camera looks at.")
@click.option("--up", default="0,1,0", show_default=True, help="Upward direction of the image.")
@click.option("--fov", type=float, default=40.0, show_default=True, help="Horizontal field of view, degrees.")
@click.option("--resolution", default="256x256", show_default=True, help="Pixels WIDTHxHEIGHT.")
@click.option("--exr", type=Path_, default=None, help="Luminance and its σ as OpenEXR.")
@click.option("--png", type=Path_, default=None, help="False-colour image with scales (.png/.svg).")
@EFFICACY
def luminance_cmd(lightfield: Path, position: str, look_at: str, up: str, fov: float, resolution: str,
                  exr: Path | None, png: Path | None, efficacy: float | None) -> None:
    """The luminance image a pinhole camera at any pose sees, with its uncertainty."""
    from filtercam.photometry.nearfield import PinholeCamera, luminance_image

    _outputs(exr=exr, png=png)
    w, h = _pair(resolution, "--resolution", integer=True)
    if not (math.isfinite(fov) and 0 < fov < 180):
        raise InputError(f"--fov must lie between 0 and 180 degrees, not {fov}")
    cam = PinholeCamera(_vec(position, "--position"), _vec(look_at, "--look-at"), _vec(up, "--up"), fov, int(w),
                        int(h))
    lf = _load(lightfield)
    img = luminance_image(lf, cam, efficacy)
    written = _image_outputs(img, exr, png, f"seen from {position} mm", {})
    click.echo(f"{img.quantity} up to {img.values.max():.4g} {img.unit}; wrote " + ", ".join(map(str, written)))
