# SPDX-License-Identifier: MIT
"""Physical filter masks: split the 2D tensor-product dual filter into non-negative films with transmission in [0, 1].

A film transmits T in [0, 1]; the dual Φ′ is signed for every basis but the box. docs/masks.md derives the two
splits offered here and their light efficiency and noise; docs/theory.md §3 the un-scaling of the readings:

* "posneg": Φ′ = Φ′₊ − Φ′₋ (pointwise positive and negative parts), one film per part, each scaled to peak 1;
* "offset": Φ′ = (Φ′ + c·χ) − c·χ with c = −min Φ′ and χ the support's indicator: one film with the offset part,
  scaled to peak 1, and an open-aperture pass (T = χ).

Every pass p has T_p = κ_p · P_p (P_p its non-negative part of Φ′(ξ/h)Φ′(η/h)), a sign σ_p and a weight w_p with

    Φ′(ξ/h)·Φ′(η/h) = Σ_p σ_p · w_p · T_p(ξ, η),        E_mn = (1 / h²) · Σ_p σ_p · w_p · E^phys_p,

w_p = 1/κ_p for a scaled part and w = c for the open aperture. The masks are sampled on a square pixel grid
(pixel (i, j) centred at ξ_i = (i + ½ − N/2)·Δ, column i ↔ +x, row j ↔ +y, like the sensor); each pixel holds
the exact average of Φ′ over the pixel, so the film's integral matches the filter's.
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from filtercam.errors import InputError
from filtercam.progress import Advance, Progress, no_progress

Split = Literal["posneg", "offset"]
SPLITS: tuple[Split, ...] = ("posneg", "offset")
FloatArray = npt.NDArray[np.float64]
DualFunction = Callable[[FloatArray], FloatArray]

MM_PER_INCH = 25.4
QUANT_LEVELS = 65535  # 16-bit film levels: value / 65535 = transmission
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(6)
_SUBINTERVALS = 4
# Full-size arrays are computed in blocks of rows of about this many elements: each numpy call then takes well under
# 0.1 s, so Ctrl-C (handled between calls) is honoured at once and progress can be shown.
BLOCK_ELEMENTS = 1 << 21


def row_blocks(rows: int, cols: int, advance: Advance | None = None) -> Iterator[slice]:
    """Slices of consecutive rows, about BLOCK_ELEMENTS elements each; `advance(rows done)` after each."""
    step = max(1, BLOCK_ELEMENTS // max(1, cols))
    for r in range(0, rows, step):
        yield slice(r, min(rows, r + step))
        if advance is not None:
            advance(min(rows, r + step) - r)


@dataclass(frozen=True)
class MaskPass:
    """One film (one exposure pass): transmission on the pixel grid and how it enters the recombination."""

    name: str                 # "positive", "negative", "offset", "open"
    transmission: FloatArray  # T in [0, 1], shape (N, N), row j ↔ η (+y), column i ↔ ξ (+x)
    sign: int                 # σ_p: +1 or −1
    weight: float             # w_p: multiplies T_p (and the physical reading E^phys_p) in the recombination
    scale: float              # κ_p: T_p = κ_p · P_p (1 for the open aperture)

    @property
    def efficiency(self) -> float:
        """Mean transmission over the support = this pass's light relative to an open aperture of the support."""
        return float(self.transmission.mean())

    def quantized(self) -> npt.NDArray[np.uint16]:
        """The 16-bit film levels round(T · 65535)."""
        t = self.transmission
        out = np.empty(t.shape, dtype=np.uint16)
        for b in row_blocks(t.shape[0], t[0].size if t.ndim > 1 else 1):
            out[b] = np.round(t[b] * QUANT_LEVELS)
        return out


@dataclass(frozen=True)
class MaskSet:
    """All passes realising one dual filter Φ′ on spacing h, plus what is needed to label and un-scale them."""

    basis: str
    dual: str
    split: Split
    spacing_mm: float
    support: tuple[float, float]  # support of Φ′ in units of h (unit spacing)
    pixel_mm: float
    filter2d: FloatArray          # Φ′(ξ/h)·Φ′(η/h), pixel averages (dimensionless, unit-spacing Φ′)
    profile: FloatArray           # the 1D pixel averages of Φ′(ξ/h): filter2d = outer(profile, profile)
    passes: tuple[MaskPass, ...]
    offset: float = 0.0           # c of the offset split (0 for posneg)
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def size_mm(self) -> float:
        """Edge length of the mask image (N · Δ), ≥ the support width."""
        return float(self.filter2d.shape[0] * self.pixel_mm)

    @property
    def pixels(self) -> int:
        """N: the mask image is N × N pixels."""
        return int(self.filter2d.shape[0])

    def recombine(self, quantized: bool = False) -> FloatArray:
        """Σ_p σ_p · w_p · T_p — equals `filter2d` (to 16-bit quantisation when `quantized`)."""
        total = np.zeros_like(self.filter2d)
        for p in self.passes:
            t = p.quantized() / QUANT_LEVELS if quantized else p.transmission
            total += p.sign * p.weight * t
        return total

    def unscale(self, readings: dict[str, float | FloatArray]) -> float | FloatArray:
        """E_mn from the physical readings of every pass (keyed by pass name): (1/h²) Σ_p σ_p w_p E^phys_p."""
        missing = [p.name for p in self.passes if p.name not in readings]
        if missing:
            raise InputError(f"missing readings for pass(es): {', '.join(missing)}")
        total: float | FloatArray = 0.0
        for p in self.passes:
            total = total + p.sign * p.weight * np.asarray(readings[p.name], dtype=np.float64)
        return total / self.spacing_mm**2

    @property
    def snr_relative(self) -> float:
        """Shot-noise-limited SNR of the recombined reading for a uniform source, relative to one open-aperture
        exposure of the same support (each pass exposed as long as the reference): 1/√(A Σ_p w_p² ∫T_p) · ∫Φ′."""
        area = self.filter2d.size  # in pixels; the ratio is grid independent
        signal = float(self.filter2d.sum())
        var = sum(p.weight**2 * float(p.transmission.sum()) for p in self.passes)
        return abs(signal) / math.sqrt(area * var)

    @property
    def snr_vs_box(self) -> float:
        """The same SNR relative to the box filter of the same spacing (an h × h open film, the self-dual box):
        comparable across bases and supports; 1 for the box itself."""
        return self.snr_relative * self.size_mm / self.spacing_mm

    @property
    def light_efficiency(self) -> float:
        """Mean transmission over all passes (total light collected per pass-exposure, relative to open)."""
        return float(np.mean([p.efficiency for p in self.passes]))


def pixel_pitch_mm(dpi: float | None = None, pixel_um: float | None = None) -> float:
    """Film pixel pitch in mm from exactly one of `dpi` or `pixel_um`."""
    if (dpi is None) == (pixel_um is None):
        raise InputError("give exactly one of dpi or pixel size in µm")
    if dpi is not None:
        if not (np.isfinite(dpi) and 1.0 <= dpi <= 1.0e5):
            raise InputError(f"dpi must be in [1, 100000], got {dpi!r}")
        return MM_PER_INCH / float(dpi)
    assert pixel_um is not None
    if not (np.isfinite(pixel_um) and 0.1 <= pixel_um <= 1.0e4):
        raise InputError(f"pixel size must be in [0.1, 10000] µm, got {pixel_um!r}")
    return float(pixel_um) * 1e-3


def pixel_averages(phi_dual: DualFunction, n: int, pixel_units: float,
                   breakpoints: npt.ArrayLike | None = None) -> FloatArray:
    """Average of Φ′ over each of n pixels of width `pixel_units` (in units of h) centred on 0.

    Gauss–Legendre (6 nodes) on every interval between consecutive pixel edges and `breakpoints` (the knots of the
    piecewise-polynomial Φ′): exact for pieces of degree ≤ 11. Without breakpoints each pixel is split into 4
    sub-intervals; a knot inside one then costs that sub-interval's quadrature error.
    """
    edges = (np.arange(n + 1) - 0.5 * n) * pixel_units
    if breakpoints is None:
        fine = (edges[:-1, None] + (np.arange(_SUBINTERVALS)[None, :] / _SUBINTERVALS) * pixel_units).ravel()
        cuts = np.append(fine, edges[-1])
    else:
        knots = np.asarray(breakpoints, dtype=np.float64).ravel()
        inside = knots[(knots > edges[0]) & (knots < edges[-1])]
        cuts = np.unique(np.concatenate([edges, inside]))
    lo, hi = cuts[:-1], cuts[1:]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    x = mid[:, None] + half[:, None] * _GL_NODES[None, :]
    vals = np.asarray(phi_dual(x.reshape(-1)), dtype=np.float64).reshape(x.shape)
    if not np.all(np.isfinite(vals)):
        raise InputError("the dual filter returned non-finite values")
    pieces = (vals * _GL_WEIGHTS).sum(axis=1) * half
    starts = np.searchsorted(cuts, edges[:-1])
    return np.add.reduceat(pieces, starts) / pixel_units


# Full-size float64 arrays alive at the peak of a design: the 2D filter, the passes of both splits and the
# temporaries of the split (the CLI reports the other split too); PNG encoding adds 16-bit copies.
PEAK_ARRAYS = 7


def film_pixels(support: tuple[float, float], spacing_mm: float, pixel_mm: float) -> int:
    """Pixels per side of the film grid: centred on the filter, covering the support; InputError if unusable."""
    lo, hi = support
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise InputError(f"dual support must be a finite interval, got [{lo}, {hi}]")
    if not (np.isfinite(spacing_mm) and spacing_mm > 0):
        raise InputError(f"spacing must be a positive length in mm, got {spacing_mm!r}")
    half = max(abs(lo), abs(hi)) * spacing_mm
    n = int(np.ceil(2.0 * half / pixel_mm - 1e-9))
    if n < 8:
        raise InputError(f"film pixel {pixel_mm * 1e3:.1f} µm is too coarse for a {2 * half:g} mm filter "
                         f"({n} pixels; need ≥ 8)")
    if n > 20000:
        raise InputError(f"mask would be {n} × {n} pixels; choose a coarser resolution (≤ 20000 per side)")
    return n


def _proc_kib(path: str, key: str) -> int | None:
    try:
        with open(path, encoding="ascii") as f:
            for line in f:
                if line.startswith(key):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def available_memory_bytes() -> int:
    """What this process can still allocate: MemAvailable of /proc/meminfo (no swapping), and no more than its
    address-space limit (ulimit -v) minus what it already maps."""
    kib = _proc_kib("/proc/meminfo", "MemAvailable:")
    have = kib * 1024 if kib is not None else os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        mapped = (_proc_kib("/proc/self/status", "VmSize:") or 0) * 1024
        have = min(have, max(0, soft - mapped))
    return have


def check_memory(n: int, pixel_mm: float, available: int | None = None) -> None:
    """InputError before allocating if an n × n design needs more memory than is available."""
    need = PEAK_ARRAYS * 8 * n * n
    have = available_memory_bytes() if available is None else available
    if need > have:
        raise InputError(f"a {n} × {n} pixel mask ({25.4 / pixel_mm:.0f} dpi) needs about {need / 1e9:.1f} GB of "
                         f"memory, {have / 1e9:.1f} GB are available: lower --dpi (or raise --pixel-um)")


def sample_profile(phi_dual: DualFunction, support: tuple[float, float], spacing_mm: float,
                   pixel_mm: float, breakpoints: npt.ArrayLike | None = None) -> FloatArray:
    """Φ′(ξ/h) averaged over the film pixels of one row; the grid is centred on the filter and covers the support.
    The 2D film is the outer product of this profile with itself (the exact average of the tensor product)."""
    n = film_pixels(support, spacing_mm, pixel_mm)
    return pixel_averages(phi_dual, n, pixel_mm / spacing_mm, breakpoints)


def film_biorth_error(profile: FloatArray, pixel_units: float, basis: DualFunction, basis_support: tuple[float, float],
                      basis_breakpoints: npt.ArrayLike | None = None) -> float:
    """max_j |∫ film(x) Φ(x − j) dx − δ_j0| of the pixelated 1D profile (unit spacing): how much the film's
    piecewise-constant sampling costs in biorthogonality (Eq. 3). O((Δ/h)²) for a smooth Φ′."""
    n = profile.size
    half = 0.5 * n * pixel_units
    bp = None if basis_breakpoints is None else np.asarray(basis_breakpoints, dtype=np.float64)
    worst = 0.0
    for j in range(int(np.floor(-half - basis_support[1])), int(np.ceil(half - basis_support[0])) + 1):
        def basis_j(x: FloatArray, j: int = j) -> FloatArray:
            return basis(x - j)

        shifted = pixel_averages(basis_j, n, pixel_units, None if bp is None else bp + j)
        value = float(np.dot(profile, shifted)) * pixel_units
        worst = max(worst, abs(value - (1.0 if j == 0 else 0.0)))
    return worst


def _blockwise(filter2d: FloatArray, fill: Callable[[FloatArray], FloatArray], advance: Advance) -> FloatArray:
    """fill(rows of filter2d) for every block of rows, into a new array."""
    out = np.empty_like(filter2d)
    for b in row_blocks(filter2d.shape[0], filter2d[0].size, advance):
        out[b] = fill(filter2d[b])
    return out


def split_mask(filter2d: FloatArray, split: Split, common_scale: bool = False,
               progress: Progress = no_progress) -> tuple[tuple[MaskPass, ...], float]:
    """Non-negative passes realising `filter2d` and the offset c (0 for posneg). Scaled to peak transmission 1
    per pass (or, with `common_scale`, one κ for both posneg passes). Computed in blocks of rows (row_blocks) and
    reported to `progress` in rows: phase "range" (the extremes), then "split …" (every film)."""
    if split not in SPLITS:
        raise InputError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    rows = filter2d.shape[0]
    hi, lo = -math.inf, math.inf
    with progress("range", rows) as advance:
        for b in row_blocks(rows, filter2d[0].size, advance):
            hi, lo = max(hi, float(filter2d[b].max())), min(lo, float(filter2d[b].min()))
    peak = max(hi, -lo)
    if not peak > 0.0:
        raise InputError("the dual filter is zero on the mask grid")
    neg_peak = max(0.0, -lo)
    if neg_peak <= 1e-15 * peak:  # non-negative filter (box): one pass in either split
        kappa = 1.0 / hi
        with progress(f"split {split}", rows) as advance:
            return (MaskPass("positive", _blockwise(filter2d, lambda f: np.clip(f, 0.0, None) * kappa, advance), +1,
                             1.0 / kappa, kappa),), 0.0
    with progress(f"split {split}", 2 * rows) as advance:
        if split == "posneg":
            k_pos, k_neg = (1.0 / peak, 1.0 / peak) if common_scale else (1.0 / max(hi, 0.0), 1.0 / neg_peak)
            pos = _blockwise(filter2d, lambda f: np.clip(f, 0.0, None) * k_pos, advance)
            neg = _blockwise(filter2d, lambda f: np.clip(-f, 0.0, None) * k_neg, advance)
            return (MaskPass("positive", pos, +1, 1.0 / k_pos, k_pos),
                    MaskPass("negative", neg, -1, 1.0 / k_neg, k_neg)), 0.0
        c = neg_peak
        kappa = 1.0 / (hi + c)  # the largest of filter2d + c (rounding is monotone)
        offset = _blockwise(filter2d, lambda f: np.clip((f + c) * kappa, 0.0, 1.0), advance)
        return (MaskPass("offset", offset, +1, 1.0 / kappa, kappa),
                MaskPass("open", _blockwise(filter2d, np.ones_like, advance), -1, c, 1.0)), c


def snapped_pixel_mm(support: tuple[float, float], spacing_mm: float, pixel_mm: float) -> float:
    """The pitch nearest below `pixel_mm` for which the (symmetric) support spans a whole number of pixels, so the
    support's ends fall on pixel edges (matters to first order for a discontinuous Φ′ such as the box)."""
    width = 2.0 * max(abs(support[0]), abs(support[1])) * spacing_mm
    return width / math.ceil(width / pixel_mm - 1e-9)


def design_masks(phi_dual: DualFunction, support: tuple[float, float], *, basis: str, dual: str,
                 spacing_mm: float, pixel_mm: float, split: Split, common_scale: bool = False,
                 breakpoints: npt.ArrayLike | None = None, snap: bool = False,
                 progress: Progress = no_progress) -> MaskSet:
    """Sample the dual on the film grid (exactly, given its knots in units of h) and split it into passes;
    `snap` first shrinks the pitch so that the support ends lie on pixel edges (snapped_pixel_mm). The film is
    built in blocks of rows, reported to `progress` (phases "filter" and "split …", in rows)."""
    if snap:
        pixel_mm = snapped_pixel_mm(support, spacing_mm, pixel_mm)
    check_memory(film_pixels(support, spacing_mm, pixel_mm), pixel_mm)
    profile = sample_profile(phi_dual, support, spacing_mm, pixel_mm, breakpoints)
    f2 = np.empty((profile.size, profile.size))
    with progress("filter", profile.size) as advance:
        for b in row_blocks(profile.size, profile.size, advance):
            f2[b] = np.multiply.outer(profile[b], profile)  # = np.outer(profile, profile), a block at a time
    passes, c = split_mask(f2, split, common_scale, progress)
    notes: tuple[str, ...] = ()
    if len(passes) == 1:
        notes = ("the dual filter is non-negative: a single pass realises it",)
    return MaskSet(basis=basis, dual=dual, split=split, spacing_mm=float(spacing_mm),
                   support=(float(support[0]), float(support[1])), pixel_mm=float(pixel_mm), filter2d=f2,
                   profile=profile, passes=passes, offset=c, notes=notes)
