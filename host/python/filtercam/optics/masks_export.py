# SPDX-License-Identifier: MIT
"""Export mask passes for fabrication: 16-bit greyscale PNG (value = transmission, dpi in pHYs) and SVG (the mask as
an embedded PNG or a grid of grey rectangles, with alignment fiducials, a scale bar and labels), plus a JSON
manifest with the scale factors needed to un-scale the measurements. Every file is written atomically."""
from __future__ import annotations

import base64
import io
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Literal
from xml.sax.saxutils import escape

import numpy as np
import numpy.typing as npt
from PIL import Image

from filtercam.atomic import atomic_write_bytes, atomic_write_text
from filtercam.errors import InputError
from filtercam.optics.masks import MM_PER_INCH, MaskPass, MaskSet
from filtercam.progress import Advance, Progress, no_progress

if TYPE_CHECKING:
    from _typeshed import ReadableBuffer

SvgMode = Literal["image", "rects"]
MARGIN_MM = 12.0
FIDUCIAL_OFFSET_MM = 6.0
FIDUCIAL_RADIUS_MM = 1.5
LABEL_STRIP_MM = 36.0
MIN_PAGE_WIDTH_MM = 130.0
FONT_MM = 2.2
FIDUCIAL_IDS = ("fiducial-nw", "fiducial-ne", "fiducial-sw", "fiducial-se")


class _CountingBuffer(io.BytesIO):
    """A BytesIO that reports every write's size (Pillow writes a PNG in chunks, so this is its progress)."""

    def __init__(self, advance: Advance) -> None:
        super().__init__()
        self._advance = advance

    def write(self, data: ReadableBuffer, /) -> int:
        self._advance(memoryview(data).nbytes)
        return super().write(data)


def png_bytes(levels: npt.NDArray[np.uint16], pixel_mm: float, advance: Advance | None = None) -> bytes:
    """A 16-bit greyscale PNG (Pillow mode "I;16") with the resolution written as dpi; `advance(bytes)` as it is
    encoded."""
    if levels.dtype != np.uint16 or levels.ndim != 2:
        raise InputError("mask levels must be a 2D uint16 array")
    img = Image.fromarray(np.ascontiguousarray(levels))
    if img.mode != "I;16":
        raise InputError(f"unexpected image mode {img.mode!r} for 16-bit levels")
    dpi = MM_PER_INCH / pixel_mm
    buf = io.BytesIO() if advance is None else _CountingBuffer(advance)
    img.save(buf, format="PNG", dpi=(dpi, dpi), optimize=False, compress_level=6)
    return buf.getvalue()


def write_png(mask_pass: MaskPass, pixel_mm: float, path: str | Path) -> Path:
    """Write one pass as a 16-bit PNG."""
    return atomic_write_bytes(path, png_bytes(mask_pass.quantized(), pixel_mm))


def _grey(v: float) -> str:
    g = int(round(255.0 * min(max(v, 0.0), 1.0)))
    return f"#{g:02x}{g:02x}{g:02x}"


def _rects(t: npt.NDArray[np.float64], x0: float, y0: float, pixel_mm: float, max_cells: int) -> list[str]:
    """The mask as ≤ max_cells × max_cells grey rectangles (block averages on integer pixel boundaries)."""
    n = t.shape[0]
    k = max(1, min(n, max_cells))
    edges = np.unique(np.round(np.linspace(0, n, k + 1)).astype(int))
    rows = np.add.reduceat(t, edges[:-1], axis=0)
    blocks = np.add.reduceat(rows, edges[:-1], axis=1)
    sizes = np.diff(edges)
    blocks = blocks / np.outer(sizes, sizes)
    out = ['<g id="mask" class="mask" shape-rendering="crispEdges">']
    for j in range(len(sizes)):
        for i in range(len(sizes)):
            out.append(f'<rect x="{x0 + edges[i] * pixel_mm:.4f}" y="{y0 + edges[j] * pixel_mm:.4f}" '
                       f'width="{sizes[i] * pixel_mm:.4f}" height="{sizes[j] * pixel_mm:.4f}" '
                       f'fill="{_grey(float(blocks[j, i]))}"/>')
    out.append("</g>")
    return out


def _fiducial(fid: str, cx: float, cy: float) -> str:
    r, arm = FIDUCIAL_RADIUS_MM, 2.0 * FIDUCIAL_RADIUS_MM
    return (f'<g id="{fid}" class="fiducial" data-x-mm="{cx:.4f}" data-y-mm="{cy:.4f}">'
            f'<circle cx="{cx:.4f}" cy="{cy:.4f}" r="{r}" fill="none" stroke="black" stroke-width="0.1"/>'
            f'<line x1="{cx - arm:.4f}" y1="{cy:.4f}" x2="{cx + arm:.4f}" y2="{cy:.4f}" stroke="black" '
            f'stroke-width="0.05"/>'
            f'<line x1="{cx:.4f}" y1="{cy - arm:.4f}" x2="{cx:.4f}" y2="{cy + arm:.4f}" stroke="black" '
            f'stroke-width="0.05"/></g>')


def _scale_bar(x: float, y: float, size_mm: float) -> list[str]:
    length = 10.0 if size_mm >= 12.0 else 1.0
    out = [f'<g id="scale-bar" class="scale-bar" data-length-mm="{length:g}">',
           f'<rect x="{x:.4f}" y="{y:.4f}" width="{length}" height="0.6" fill="black"/>']
    for k in range(11):
        xt = x + k * length / 10.0
        h = 1.6 if k in (0, 5, 10) else 1.0
        out.append(f'<line x1="{xt:.4f}" y1="{y:.4f}" x2="{xt:.4f}" y2="{y - h:.4f}" stroke="black" '
                   f'stroke-width="0.08"/>')
    out.append(f'<text x="{x + length + 1.5:.4f}" y="{y + 0.6:.4f}" font-size="{FONT_MM}" '
               f'font-family="sans-serif">{length:g} mm</text></g>')
    return out


def _step_wedge(x: float, y: float) -> list[str]:
    """Eleven patches of transmission 0, 0.1, …, 1 to measure the film's response (print linearisation)."""
    out = ['<g id="step-wedge" class="step-wedge">']
    for k in range(11):
        out.append(f'<rect x="{x + 3.0 * k:.4f}" y="{y - 3.0:.4f}" width="3" height="3" fill="{_grey(k / 10.0)}" '
                   f'stroke="#808080" stroke-width="0.03" data-transmission="{k / 10.0:.1f}"/>')
    out.append(f'<text x="{x + 34.0:.4f}" y="{y:.4f}" font-size="{FONT_MM}" font-family="sans-serif">'
               f'T = 0 ... 1 step wedge</text></g>')
    return out


def label_lines(masks: MaskSet, mask_pass: MaskPass) -> list[tuple[str, str]]:
    """(id, text) of the labels printed on the SVG (each line ≤ ~90 characters)."""
    lo, hi = masks.support
    dpi = MM_PER_INCH / masks.pixel_mm
    index = 1 + [p.name for p in masks.passes].index(mask_pass.name)
    half = 0.5 * masks.size_mm + FIDUCIAL_OFFSET_MM
    return [
        ("label-basis", f"basis: {masks.basis} | dual: {masks.dual} | split: {masks.split}"),
        ("label-pass", f"pass: {mask_pass.name} (sign {mask_pass.sign:+d}), {index} of {len(masks.passes)}"),
        ("label-scale", f"scale factor kappa = {mask_pass.scale:.9g} | weight w = {mask_pass.weight:.9g}"),
        ("label-recombine", f"offset c = {masks.offset:.9g} | E_mn = (1/h^2) * sum(sign * w * E_phys)"),
        ("label-size", f"size: {masks.size_mm:.3f} x {masks.size_mm:.3f} mm | N = {masks.pixels} px | "
                       f"pixel {masks.pixel_mm * 1e3:.3f} um ({dpi:.1f} dpi)"),
        ("label-spacing", f"spacing h = {masks.spacing_mm:g} mm | support [{lo:g}, {hi:g}] h"),
        ("label-convention", "grey = transmission (white = clear); column -> +x, row -> +y (sensor-side view)"),
        ("label-fiducials", f"fiducial centres at (+-{half:.3f}, +-{half:.3f}) mm from the filter centre"),
    ]


def svg_text(masks: MaskSet, mask_pass: MaskPass, mode: SvgMode = "image", max_cells: int = 256,
             png: bytes | None = None) -> str:
    """The SVG document (mm units) of one pass; mode "image" embeds `png` (the pass's PNG, encoded here if None)."""
    if mode not in ("image", "rects"):
        raise InputError(f"SVG mode must be 'image' or 'rects', got {mode!r}")
    size = masks.size_mm
    page_w, page_h = max(size + 2 * MARGIN_MM, MIN_PAGE_WIDTH_MM), size + 2 * MARGIN_MM + LABEL_STRIP_MM
    x0, y0 = 0.5 * (page_w - size), MARGIN_MM
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" version="1.1" '
        f'width="{page_w:.4f}mm" height="{page_h:.4f}mm" viewBox="0 0 {page_w:.4f} {page_h:.4f}">',
        f'<title>filtercam mask: {escape(masks.basis)} / {escape(masks.dual)} / {escape(mask_pass.name)}</title>',
        f'<rect x="0" y="0" width="{page_w:.4f}" height="{page_h:.4f}" fill="white"/>',
    ]
    if mode == "image":
        png = png_bytes(mask_pass.quantized(), masks.pixel_mm) if png is None else png
        data = base64.b64encode(png).decode("ascii")
        parts.append(f'<image id="mask" class="mask" x="{x0:.4f}" y="{y0:.4f}" width="{size:.4f}" '
                     f'height="{size:.4f}" preserveAspectRatio="none" style="image-rendering:pixelated" '
                     f'xlink:href="data:image/png;base64,{data}"/>')
    else:
        parts += _rects(mask_pass.transmission, x0, y0, masks.pixel_mm, max_cells)
    parts.append(f'<rect id="mask-outline" x="{x0:.4f}" y="{y0:.4f}" width="{size:.4f}" height="{size:.4f}" '
                 f'fill="none" stroke="#808080" stroke-width="0.05" stroke-dasharray="0.5,0.5"/>')
    off = FIDUCIAL_OFFSET_MM
    corners = ((x0 - off, y0 - off), (x0 + size + off, y0 - off), (x0 - off, y0 + size + off),
               (x0 + size + off, y0 + size + off))
    parts += [_fiducial(fid, cx, cy) for fid, (cx, cy) in zip(FIDUCIAL_IDS, corners, strict=True)]
    parts.append(f'<g id="orientation"><text x="{x0 + size / 2:.4f}" y="{y0 - 2.0:.4f}" font-size="{FONT_MM}" '
                 f'font-family="sans-serif" text-anchor="middle">+x →</text>'
                 f'<text x="{x0 - 2.0:.4f}" y="{y0 + size / 2:.4f}" font-size="{FONT_MM}" font-family="sans-serif" '
                 f'text-anchor="end">+y ↓</text></g>')
    base = y0 + size + off + FIDUCIAL_RADIUS_MM + 5.0
    parts += _scale_bar(MARGIN_MM, base, size)
    parts += _step_wedge(MARGIN_MM + 30.0, base + 0.6)
    for k, (lid, text) in enumerate(label_lines(masks, mask_pass)):
        parts.append(f'<text id="{lid}" class="label" x="{MARGIN_MM:.4f}" y="{base + 5.0 + k * 1.5 * FONT_MM:.4f}" '
                     f'font-size="{FONT_MM}" font-family="sans-serif">{escape(text)}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def manifest(masks: MaskSet, files: dict[str, dict[str, str]],
             extra: dict[str, object] | None = None) -> dict[str, object]:
    """Everything needed to un-scale readings and to identify the films (JSON-serialisable)."""
    return {
        "format": "filtercam-masks/1",
        "basis": masks.basis, "dual": masks.dual, "split": masks.split,
        "spacing_mm": masks.spacing_mm, "support_h": list(masks.support),
        "pixel_mm": masks.pixel_mm, "dpi": MM_PER_INCH / masks.pixel_mm, "pixels": masks.pixels,
        "size_mm": masks.size_mm, "offset_c": masks.offset,
        "recombination": "E_mn = (1/h^2) * sum_p sign_p * weight_p * E_phys_p",
        "snr_relative_to_open": masks.snr_relative,
        "snr_relative_to_box": masks.snr_vs_box,
        "passes": [{"name": p.name, "sign": p.sign, "weight": p.weight, "scale": p.scale,
                    "efficiency": p.efficiency, "files": files.get(p.name, {})} for p in masks.passes],
        "notes": list(masks.notes),
        **(extra or {}),
    }


def export_all(masks: MaskSet, out_dir: str | Path, stem: str | None = None, svg_mode: SvgMode = "image",
               extra: dict[str, object] | None = None, progress: Progress = no_progress) -> Path:
    """Write <stem>-<pass>.png / .svg for every pass and <stem>.json (with `extra` merged in); returns its path.
    Each pass's PNG is encoded once (the SVG embeds the same bytes), reported to `progress` in bytes."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output directory {out}: {e.strerror}") from e
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", stem or f"{masks.basis}-{masks.dual}-{masks.split}").strip("-.")
    files: dict[str, dict[str, str]] = {}
    for p in masks.passes:
        with progress(f"encode {p.name}", None) as advance:
            data = png_bytes(p.quantized(), masks.pixel_mm, advance)
        png = atomic_write_bytes(out / f"{stem}-{p.name}.png", data)
        svg = atomic_write_text(out / f"{stem}-{p.name}.svg", svg_text(masks, p, svg_mode, png=data))
        files[p.name] = {"png": png.name, "svg": svg.name}
    return atomic_write_text(out / f"{stem}.json", json.dumps(manifest(masks, files, extra), indent=2) + "\n")
