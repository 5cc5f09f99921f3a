# SPDX-License-Identifier: MIT
"""`filtercam calibrate filter`: the measured transmission of printed masks from flatbed scans (docs/calibration.md)."""
from __future__ import annotations

import json
from pathlib import Path

import click

from filtercam.errors import InputError


@click.group("calibrate")
def calibrate() -> None:
    """Measure a real head: its printed filter (docs/calibration.md)."""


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
