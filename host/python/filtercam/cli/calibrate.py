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


def _pinhole_arg(values: tuple[str, ...]) -> dict[str, list[tuple[float, Path]]]:
    from filtercam.cli.plan import parse_numbers

    scans: dict[str, list[tuple[float, Path]]] = {}
    for v in values:
        name, sep, rest = v.partition(":")
        dz, sep2, folder = rest.partition("=")
        if not (sep and sep2 and name and dz and folder):
            raise InputError(f"--pinhole takes PASS:DZ=DIR (e.g. positive:0=pinhole-pos-0), not {v!r}")
        scans.setdefault(name, []).append((parse_numbers(dz, "--pinhole height offset", 1)[0], Path(folder)))
    for name, heights in scans.items():
        if len({dz for dz, _ in heights}) != len(heights):
            raise InputError(f"--pinhole gives pass {name!r} twice at the same height offset")
    return scans


@calibrate.command("filter")
@click.argument("manifest", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--scan", "scans", multiple=True, metavar="PASS=FILE",
              help="Flatbed transmission scan (greyscale PNG/TIFF, flat-fielded) of one pass; repeat per pass.")
@click.option("--dpi", type=float, help="Flatbed scan resolution (dots per inch).")
@click.option("--pinhole", "pinholes", multiple=True, metavar="PASS:DZ=DIR",
              help="Instead of flatbed scans: the data set of a pinhole scan through the head with film PASS, the "
                   "source DZ mm above the geometry scan's first height; repeat per pass and height.")
@click.option("--open", "open_scans", multiple=True, metavar="DZ=DIR",
              help="With --pinhole: the data set of the pinhole with the film removed, at each height DZ.")
@click.option("--geometry", "geometry_file", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="The head's geometry calibration (`filtercam calibrate geometry`): required with --pinhole (it "
                   "registers the film to the sensor and locates the pinhole); the file written refers to it.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Calibration file to write (JSON).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable summary.")
def filter_cmd(manifest: Path, scans: tuple[str, ...], dpi: float | None, pinholes: tuple[str, ...],
               open_scans: tuple[str, ...], geometry_file: Path | None, out: Path, as_json: bool) -> None:
    """Measure every pass of the masks described by MANIFEST (from `filtercam filters design`): from flatbed scans
    (--scan, --dpi) or through the head from pinhole scans (--pinhole, --open, --geometry)."""
    from filtercam.optics.calibration_io import calibrate_filter, calibrate_filter_pinhole, write_calibration

    if bool(scans) == bool(pinholes):
        raise InputError("give flatbed scans (--scan PASS=FILE --dpi N) or pinhole scans through the head "
                         "(--pinhole PASS:DZ=DIR --open DZ=DIR --geometry FILE), one of the two")
    if scans:
        if dpi is None or not dpi > 0:
            raise InputError(f"--dpi must be given and positive with --scan, not {dpi}")
        if open_scans:
            raise InputError("--open belongs to --pinhole; flatbed scans need no open exposure")
        record = calibrate_filter(manifest, _scan_arg(scans), dpi, geometry_file)
    else:
        if geometry_file is None or not open_scans:
            raise InputError("--pinhole needs --geometry FILE (the head's geometry calibration) and --open DZ=DIR "
                             "(the pinhole with the film removed) at every height")
        if dpi is not None:
            raise InputError("--dpi belongs to flatbed scans (--scan), not to --pinhole")
        record = calibrate_filter_pinhole(manifest, _pinhole_arg(pinholes), _height_scans(open_scans, "--open"),
                                          geometry_file)
    write_calibration(record, out)
    summary = {"out": str(out), "id": record["id"], "method": record["method"],
               "biorth_defect": record["biorth_defect"],
               "passes": {p["name"]: {k: p[k] for k in ("biorth_defect", "fiducial_rms_px") if k in p}
                          for p in record["passes"]}}
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(f"wrote {out} ({record['id'][:19]}…, {record['method']}): biorthogonality defect "
               f"{record['biorth_defect']:.3e}")
    for name, p in summary["passes"].items():
        rms = f", fiducial fit rms {p['fiducial_rms_px']:.3f} px" if "fiducial_rms_px" in p else ""
        click.echo(f"  {name}: defect share {p['biorth_defect']:.3e}{rms}")


def _height_scans(values: tuple[str, ...], option: str = "--scan") -> list[tuple[float, Path]]:
    from filtercam.cli.plan import parse_numbers

    scans = []
    for v in values:
        dz, sep, folder = v.partition("=")
        if not sep or not folder:
            raise InputError(f"{option} takes DZ=DIR (the source height offset in mm and its data set), not {v!r}")
        scans.append((parse_numbers(dz, f"{option} height offset", 1)[0], Path(folder)))
    scans.sort(key=lambda s: s[0])
    if option == "--scan" and scans[0][0] != 0.0:
        raise InputError("one --scan must be at height offset 0 (the height the --source Z refers to)")
    if len({dz for dz, _ in scans}) != len(scans):
        raise InputError(f"two {option} options have the same height offset")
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
