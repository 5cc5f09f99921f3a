# SPDX-License-Identifier: MIT
"""`filtercam reconstruct DIR`: the light field of a data set as OpenEXR, with PNG previews (docs/dataset.md)."""
from __future__ import annotations

from pathlib import Path

import click

from filtercam.cli.plan import parse_numbers


@click.command("reconstruct")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option("--mode", type=click.Choice(["exact", "approx"]), default="exact", show_default=True,
              help="Exact (Eq. 7, with propagated variance) or approximate (Eq. 11-12) reconstruction.")
@click.option("--out", "out_file", type=click.Path(dir_okay=False, path_type=Path),
              help="Light-field file (default: DIR/lightfield_MODE.exr).")
@click.option("--viewpoint", default=None, help="Preview viewpoint X,Y,DIST in mm (DIST behind S; default: "
                                                 "the grid centre at the sensor distance d).")
def reconstruct(folder: Path, mode: str, out_file: Path | None, viewpoint: str | None) -> None:
    """Combine the passes, reconstruct, write the light field (OpenEXR) and previews (PNG mosaic and a view)."""
    from filtercam.scan import dataset, lightfield

    manifest = dataset.read_manifest(folder)
    g, s = manifest["geometry"], manifest["sensor"]
    preview = lightfield.MosaicPreview(g["nx"], g["ny"], s["height_px"], s["width_px"])
    lf = lightfield.reconstruct_dataset(folder, mode, manifest, preview)  # type: ignore[arg-type]
    out = out_file if out_file is not None else folder / f"lightfield_{mode}.exr"
    lightfield.write_lightfield(out, lf, manifest)
    vx, vy, dv = (parse_numbers(viewpoint, "--viewpoint", 3) if viewpoint is not None
                  else (0.0, 0.0, float(manifest["geometry"]["d_mm"])))
    preview.write(folder / "preview_mosaic.png")
    lightfield.write_view_png(folder / "preview_view.png", lightfield.render_view(lf, vx, vy, dv))
    click.echo(f"wrote {out} ({lf.values.shape[0]} x {lf.values.shape[1]} positions x "
               f"{lf.values.shape[3]} x {lf.values.shape[2]} directions), preview_mosaic.png, preview_view.png")
