# SPDX-License-Identifier: MIT
"""`filtercam filters design`: printable masks (16-bit PNG + SVG + manifest) for a basis's dual filter."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, cast

import click


@click.group("filters")
def filters() -> None:
    """Design physical filters (masks) for the measurement (docs/masks.md)."""


def _pass_rows(ms: Any) -> list[dict[str, Any]]:
    return [{"name": p.name, "sign": p.sign, "scale": p.scale, "weight": p.weight, "efficiency": p.efficiency}
            for p in ms.passes]


@filters.command("design")
@click.option("--basis", required=True, help="Reconstruction basis: box, hat, bell, bspline2, bspline3.")
@click.option("--dual", default="compact", show_default=True, type=click.Choice(["exact", "compact"]),
              help="Exact (truncated) dual in the span of the basis, or a compactly supported dual.")
@click.option("--support", type=float, help="Compact dual: support width in units of h (e.g. 4 for the bell).")
@click.option("--degree", type=int, help="Compact dual: spline degree (default: the basis's).")
@click.option("--refine", type=int, help="Compact dual: knots per unit length (default: the basis's).")
@click.option("--objective", type=click.Choice(["min-l2", "smooth"]), default="min-l2", show_default=True,
              help="Compact dual: which admissible dual to pick.")
@click.option("--tolerance", type=float, default=1e-6, show_default=True,
              help="Exact dual: truncation bound on the biorthogonality error (16-bit films resolve ~1e-5).")
@click.option("--spacing-mm", type=float, required=True, help="Position spacing h in mm.")
@click.option("--dpi", type=float, help="Film resolution in dots per inch (default 2400).")
@click.option("--pixel-um", type=float, help="Film pixel size in um (instead of --dpi).")
@click.option("--split", type=click.Choice(["posneg", "offset"]), default="posneg", show_default=True,
              help="posneg: positive and negative part in two passes; offset: (dual + c) and an open aperture.")
@click.option("--snap", is_flag=True,
              help="Shrink the pixel pitch slightly so the support ends fall on pixel edges (dpi metadata follows).")
@click.option("--common-scale", is_flag=True, help="posneg: one scale factor for both passes.")
@click.option("--svg-mode", type=click.Choice(["image", "rects"]), default="image", show_default=True,
              help="SVG content: the embedded 16-bit PNG, or a grid of grey rectangles.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output directory (created if missing).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def design(basis: str, dual: str, support: float | None, degree: int | None, refine: int | None, objective: str,
           tolerance: float, spacing_mm: float, dpi: float | None, pixel_um: float | None, split: str, snap: bool,
           common_scale: bool, svg_mode: str, out_dir: Path, as_json: bool) -> None:
    """Sample the 2D dual filter on the film grid, split it into non-negative passes and export them.

    Every phase longer than a second shows its progress on stderr; Ctrl-C stops within a fraction of a second and
    leaves the previous output folder (or none): the files are written as a set."""
    from filtercam.atomic import OutputSet
    from filtercam.optics import masks, masks_export
    from filtercam.optics.dual_filters import resolve_dual
    from filtercam.progress import tqdm_progress

    progress = tqdm_progress(not as_json, delay_s=1.0, unit_scale=True)
    pixel_mm = masks.pixel_pitch_mm(dpi=2400.0 if dpi is None and pixel_um is None else dpi, pixel_um=pixel_um)
    with OutputSet(out_dir) as out:  # checked before the design; the whole set of files or the previous one
        split_t = cast(masks.Split, split)
        df = resolve_dual(basis, dual, support, degree=degree, refine=refine, objective=objective, tolerance=tolerance)
        ms = masks.design_masks(df.phi, df.support, basis=df.basis, dual=df.label, spacing_mm=spacing_mm,
                                pixel_mm=pixel_mm, split=split_t, common_scale=common_scale,
                                breakpoints=df.breakpoints, snap=snap, progress=progress)
        film_err = masks.film_biorth_error(ms.profile, ms.pixel_mm / ms.spacing_mm, df.basis_phi, df.basis_support,
                                           df.basis_breakpoints)
        checks: dict[str, object] = {"dual_label": df.label, "biorth_error_design": df.biorth_error,
                                     "biorth_error_film": film_err, "dual_l2_norm": df.l2_norm}
        written = masks_export.export_all(ms, out.path, stem=f"{df.basis}-{df.kind}-{split}",
                                          svg_mode=cast(masks_export.SvgMode, svg_mode), extra=checks,
                                          progress=progress)
        manifest = out.commit() / written.name
    other_split: masks.Split = "offset" if split == "posneg" else "posneg"
    other_passes, other_c = masks.split_mask(ms.filter2d, other_split, progress=progress)
    other = masks.MaskSet(basis=ms.basis, dual=ms.dual, split=other_split, spacing_mm=ms.spacing_mm,
                          support=ms.support, pixel_mm=ms.pixel_mm, filter2d=ms.filter2d, profile=ms.profile,
                          passes=other_passes,
                          offset=other_c)
    if as_json:
        click.echo(json.dumps({
            "basis": ms.basis, "dual": ms.dual, "support_h": list(ms.support), "biorth_error": df.biorth_error,
            "biorth_error_film": film_err,
            "split": ms.split, "pixels": ms.pixels, "size_mm": ms.size_mm, "pixel_mm": ms.pixel_mm,
            "offset_c": ms.offset, "passes": _pass_rows(ms), "snr_relative": ms.snr_relative,
            "snr_vs_box": ms.snr_vs_box,
            "other_split": {"split": other_split, "passes": _pass_rows(other), "snr_relative": other.snr_relative,
                            "snr_vs_box": other.snr_vs_box},
            "manifest": str(manifest),
        }, indent=2))
        return
    lo, hi = ms.support
    click.echo(f"dual filter   {df.label} of {df.basis}: support [{lo:g}, {hi:g}] h, "
               f"biorthogonality error {df.biorth_error:.1e} (design), {film_err:.1e} (film pixels)")
    click.echo(f"mask          {ms.size_mm:.3f} x {ms.size_mm:.3f} mm, {ms.pixels} x {ms.pixels} px at "
               f"{ms.pixel_mm * 1e3:.3f} um ({25.4 / ms.pixel_mm:.0f} dpi), h = {ms.spacing_mm:g} mm")
    for p in ms.passes:
        click.echo(f"pass {p.name:<8} sign {p.sign:+d}  scale kappa {p.scale:.6g}  weight {p.weight:.6g}  "
                   f"mean transmission {100 * p.efficiency:.1f}%")
    if ms.offset:
        click.echo(f"offset c      {ms.offset:.6g}")
    click.echo(f"SNR vs open   {ms.snr_relative:.3f} ({split}); {other.snr_relative:.3f} with --split {other_split} "
               "(shot noise, relative to an open aperture of the same support)")
    click.echo(f"SNR vs box    {ms.snr_vs_box:.3f} ({split}); {other.snr_vs_box:.3f} with --split {other_split} "
               "(relative to the box filter of the same spacing)")
    click.echo("un-scale      E_mn = (1/h^2) * sum(sign * weight * E_phys)  (weights in the manifest)")
    click.echo(f"wrote {manifest} and {2 * len(ms.passes)} mask files in {manifest.parent}")
