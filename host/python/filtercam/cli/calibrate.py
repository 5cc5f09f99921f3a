# SPDX-License-Identifier: MIT
"""`filtercam calibrate filter | geometry`: the measured transmission of printed masks from flatbed scans, and the
head's geometry from pinhole calibration scans (docs/calibration.md)."""
from __future__ import annotations

import json
from pathlib import Path

import click

from filtercam.errors import InputError


@click.group("calibrate")
def calibrate() -> None:
    """Measure a real head: its printed filter and its geometry (docs/calibration.md)."""


def _scan_arg(values: tuple[str, ...]) -> dict[str, Path]:
    scans: dict[str, Path] = {}
    for v in values:
        name, sep, path = v.partition("=")
        if not sep or not name or not path:
            raise InputError(f"--scan takes PASS=FILE (e.g. positive=scan-pos.png), not {v!r}")
        if name in scans:
            raise InputError(f"--scan given twice for pass {name!r}")
        scans[name] = Path(path)
    return scans


@calibrate.command("filter")
@click.argument("manifest", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--scan", "scans", multiple=True, required=True, metavar="PASS=FILE",
              help="Flatbed transmission scan (greyscale PNG/TIFF, flat-fielded) of one pass; repeat per pass.")
@click.option("--dpi", type=float, required=True, help="Scan resolution (dots per inch).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Calibration file to write (JSON).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable summary.")
def filter_cmd(manifest: Path, scans: tuple[str, ...], dpi: float, out: Path, as_json: bool) -> None:
    """Measure every pass of the masks described by MANIFEST (from `filtercam filters design`)."""
    from filtercam.optics.calibration_io import calibrate_filter, write_calibration

    if not dpi > 0:
        raise InputError(f"--dpi must be positive, not {dpi}")
    record = calibrate_filter(manifest, _scan_arg(scans), dpi)
    write_calibration(record, out)
    summary = {"out": str(out), "biorth_defect": record["biorth_defect"],
               "passes": {p["name"]: {"biorth_defect": p["biorth_defect"], "fiducial_rms_px": p["fiducial_rms_px"]}
                          for p in record["passes"]}}
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(f"wrote {out}: biorthogonality defect {record['biorth_defect']:.3e}")
    for name, p in summary["passes"].items():
        click.echo(f"  {name}: defect share {p['biorth_defect']:.3e}, fiducial fit rms {p['fiducial_rms_px']:.3f} px")


def _height_scans(values: tuple[str, ...]) -> list[tuple[float, Path]]:
    from filtercam.cli.plan import parse_numbers

    scans = []
    for v in values:
        dz, sep, folder = v.partition("=")
        if not sep or not folder:
            raise InputError(f"--scan takes DZ=DIR (the source height offset in mm and its data set), not {v!r}")
        scans.append((parse_numbers(dz, "--scan height offset", 1)[0], Path(folder)))
    scans.sort(key=lambda s: s[0])
    if scans[0][0] != 0.0:
        raise InputError("one --scan must be at height offset 0 (the height the --source Z refers to)")
    if len({dz for dz, _ in scans}) != len(scans):
        raise InputError("two --scan options have the same height offset")
    return scans


@calibrate.command("geometry")
@click.option("--scan", "scans", multiple=True, required=True, metavar="DZ=DIR",
              help="The data set of the pinhole scan with the source DZ mm above the first height; repeat per height "
                   "(two heights at a known distance separate d from the source height).")
@click.option("--film", "film_file", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=True,
              help="The head's filter calibration file (from `filtercam calibrate filter`).")
@click.option("--source", required=True, metavar="X,Y,Z",
              help="Nominal pinhole position (mm): x, y in the scan's frame and its height Z above S at DZ = 0.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Geometry calibration file to write (JSON).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable summary.")
def geometry_cmd(scans: tuple[str, ...], film_file: Path, source: str, out: Path, as_json: bool) -> None:
    """Fit d, pixel pitch, filter offset and rotation, gantry step scales and skew to pinhole scans."""
    from filtercam.cli.plan import parse_numbers
    from filtercam.optics.calibration_io import geometry_record, load_film, scan_from_datasets, write_calibration
    from filtercam.optics.geometry_fit import Pinhole, fit_geometry

    heights = _height_scans(scans)
    sx, sy, sz = parse_numbers(source, "--source", 3)
    scan, nominal = scan_from_datasets(heights)
    fit = fit_geometry(scan, load_film(film_file), nominal, Pinhole(sx, sy, sz))
    record = geometry_record(fit, film_file, heights)
    write_calibration(record, out)
    if as_json:
        click.echo(json.dumps({"out": str(out), "id": record["id"], "geometry": record["geometry"],
                               "sigma": record["sigma"], "chi2_per_dof": record["chi2_per_dof"]}, indent=2))
        return
    click.echo(f"wrote {out} ({record['id'][:19]}…), chi²/dof {record['chi2_per_dof']:.3f}")
    for name, value in record["geometry"].items():
        click.echo(f"  {name:9s} {value:+.6g} ± {record['sigma'][name]:.2g}")
