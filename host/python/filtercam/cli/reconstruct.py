# SPDX-License-Identifier: MIT
"""`filtercam reconstruct DIR`: the light field of a data set as OpenEXR, with PNG previews (docs/dataset.md)."""
from __future__ import annotations

from pathlib import Path

import click

from filtercam.cli.plan import parse_numbers


@click.command("reconstruct")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option("--mode", type=click.Choice(["exact", "approx"]), default="exact", show_default=True,
              help="Exact (Eq. 7) or approximate (Eq. 11-12) reconstruction, both with propagated variance.")
@click.option("--out", "out_file", type=click.Path(dir_okay=False, path_type=Path),
              help="Light-field file (default: DIR/lightfield_MODE.exr).")
@click.option("--viewpoint", default=None, help="Preview viewpoint X,Y,DIST in mm (DIST behind S; default: "
                                                 "the grid centre at the sensor distance d).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Reconstruct over a running dask.distributed scheduler (tcp://host:8786); DIR must be on a file "
                   "system every worker sees at the same path.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Reconstruct over a local dask cluster of this many worker processes.")
def reconstruct(folder: Path, mode: str, out_file: Path | None, viewpoint: str | None, scheduler: str | None,
                workers: int | None) -> None:
    """Combine the passes, reconstruct, write the light field (OpenEXR) and previews (PNG mosaic and a view).

    The data set is read and the light field written tile by tile: the memory does not grow with the number of
    positions (docs/dataset.md); over a dask cluster (--scheduler, --workers) the scan is staged in memory once."""
    from filtercam.scan import dataset, lightfield

    if scheduler is not None and workers is not None:
        raise click.UsageError("give --scheduler (a running cluster) or --workers (a local one), not both")

    manifest = dataset.read_manifest(folder)
    g, s = manifest["geometry"], manifest["sensor"]
    vx, vy, dv = (parse_numbers(viewpoint, "--viewpoint", 3) if viewpoint is not None else (0.0, 0.0, float(g["d_mm"])))
    view = lightfield.ViewPreview(manifest, vx, vy, dv)
    preview = lightfield.MosaicPreview(g["nx"], g["ny"], s["height_px"], s["width_px"])
    out = out_file if out_file is not None else folder / f"lightfield_{mode}.exr"
    calibrated = manifest["calibration"].get("head") is not None
    if calibrated and (scheduler is not None or workers is not None):
        raise click.UsageError("a data set with a head calibration is reconstructed in one process: "
                               "drop --scheduler / --workers")
    lf = None
    if scheduler is not None or workers is not None:
        lf = lightfield.reconstruct_dataset_dask(folder, mode, manifest, scheduler=scheduler,  # type: ignore[arg-type]
                                                 workers=workers, preview=preview)
    elif calibrated:
        lf = lightfield.reconstruct_dataset_calibrated(folder, mode, manifest, preview=preview)  # type: ignore[arg-type]
    if lf is None:
        lightfield.write_lightfield(out, folder, manifest, mode, preview=preview, view=view)  # type: ignore[arg-type]
    else:
        lightfield.write_lightfield_array(out, lf, manifest["plan_sha256"], view=view)
    preview.write(folder / "preview_mosaic.png")
    view.write(folder / "preview_view.png")
    click.echo(f"wrote {out} ({g['nx']} x {g['ny']} positions x {s['width_px']} x {s['height_px']} directions), "
               "preview_mosaic.png, preview_view.png")
