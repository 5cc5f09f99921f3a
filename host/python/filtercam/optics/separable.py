# SPDX-License-Identifier: MIT
"""Fast forward model and ground truth of planar emitters parallel to S (facing −z) behind a tensor-product filter:
textured panels (nearest or linear) and rectangles, unrotated — separable exactly — and Lambertian disks and LEDs,
separable after one fixed quadrature across the disk, whose panels that hold the image of a filter profile's jump
get product-integration weights per sensor node (docs/forward-model.md §8).

A ray from the sensor point Q through the filter point x meets the emitter at p = κx − (κ−1)Q (κ = (z + d)/d).
The geometric term (times an LED's cos^(n−1)θ′) is (1 + s)^−ν/d², s = a² + b², expanded into separable Gaussians by
generalised Gauss–Laguerre quadrature of (1 + s)^−ν = Γ(ν)^−1 ∫ t^(ν−1) e^−t e^−ts dt. For a panel

    E(Q) = Σ_r c_r Σ_ij tex[j, i] · A_ri(Q_x) · B_rj(Q_y),
    A_ri(Q_x) = ∫ Φ′(x) u_i(κx − (κ−1)Q_x − c_x) e^(−t_r ((Q_x − x)/d)²) dx    (and B alike in y),

with 1D texel profiles u_i, v_j; for a disk the texels are the chords at fixed nodes p_x,k across the disk. The
factors of disks, LEDs, rectangles and nearest-texel panels come from the C library (filtercam/separable.h: a point
factor and a chord factor, each averaged over the pixels); bilinear texels are integrated here, split at the filter
knots and at the preimages of the texel centres. Pixel averages are products of 1D averages; all leaves of a scene
meet in one matrix product (`product`). The exact C model (`forward.irradiance(..., image_tol=0)`) stays the
reference and tests/python/test_optics_separable.py compares against it.
"""
from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from filtercam.optics.forward import Filter, Head, Sensor, Source

Array = npt.NDArray[np.float64]
Index = npt.NDArray[np.int64]

X_ORDER = 4         # Gauss–Legendre nodes per smooth piece of the 1D filter integrals (polynomial × a Gaussian
                    # that varies by a few % across a piece: 4 nodes reach rounding, see the tests)
GT_ORDER = 4        # Gauss–Legendre nodes per smooth piece of a pixel (ground truth: pixels split at the kinks)
GT_SHORT = 0.1      # a piece this short against its distance to the nearest kink takes 2 nodes
GT_RULES = ((GT_ORDER, False), (8, True), (2, False))  # plain, graded (ends at a kink), short (_ground_truth_rules)
DISK_PANELS = 56    # panels across a disk (p_x = c_x + r sin θ) per filter piece it spans, where a knot's image
DISK_NODES = 2      # meets it, and Gauss–Legendre nodes per panel: a kink holds any rule to O(panel²), so the
                    # cheapest is the 2-node rule (56 × 2 errs as the 32 × 4 it replaced, with 1/8 fewer nodes, §8)
DISK_PANELS_SMOOTH = 8  # panels across a disk that no filter knot's image meets (an analytic integrand in θ)
DISK_NODES_SMOOTH = 4   # and their nodes
LAGUERRE_TOL = 1e-13  # relative error of the expanded angular factor (panels stay exact to rounding)
LAGUERRE_TOL_DISK = 1e-9  # and of disks and LEDs, whose fixed θ rule errs by 1e-7 … 3e-5 of the maximum: fewer
                          # terms (3 instead of 5–6 on the bench), each a share of every factor and of the product (§8)
LAGUERRE_SIZES = (*range(1, 17), 20, 24, 32, 48, 64)  # the smallest that reaches LAGUERRE_TOL is taken
MM2_PER_M2 = 1e6    # an LED's I0/A is per mm² of emitter, radiance per m²
JUMP_TOL = 1e-12    # a profile's jump smaller than this × its largest coefficient is rounding, not a jump
STENCIL_REACH = 128  # ground-truth pixels this many times narrower than the 1D integrals' scale: averaged from
                     # five centre values (`_Axis.centre_stencil`)
# the average over [−½, ½] of f from f(−2), …, f(2), exact for polynomials of degree ≤ 5
STENCIL = np.array([-17.0 / 5760.0, 1.0 / 24.0 + 17.0 / 1440.0, 1.0 - 1.0 / 12.0 - 17.0 / 960.0,
                    1.0 / 24.0 + 17.0 / 1440.0, -17.0 / 5760.0])


class Unsupported(Exception):
    """This image is outside the route's reach (slopes too steep for the expansion); use the exact model."""


def _jumps(profile: Any) -> Array:
    """The knots (unit spacing) where the profile jumps — between pieces, or at an end of its support where it is
    not zero — from its power coefficients (a piece's value at u = 0 is its first coefficient, at u = 1 their sum)."""
    coef = np.asarray(profile.coefficients(), dtype=np.float64).reshape(profile.npieces, profile.degree + 1)
    left = np.concatenate([[0.0], coef.sum(axis=1)])  # the value just below each knot
    right = np.concatenate([coef[:, 0], [0.0]])       # and just above it
    knots = np.asarray(profile.breakpoints(), dtype=np.float64)
    return np.asarray(knots[np.abs(right - left) > JUMP_TOL * float(np.max(np.abs(coef)))], dtype=np.float64)


def _power(source: Source, what: str) -> float:
    """ν of the angular factor (1 + s)^−ν: G (ν = 2, not in approximate mode) times an LED's cos^(n−1)θ′."""
    from filtercam.optics.forward import LED
    led = 0.5 * (source.exponent - 1.0) if isinstance(source, LED) else 0.0
    return led + (0.0 if what == "gt_approx" else 2.0)


def supported(source: Source, flt: Filter) -> bool:
    """Whether the leaf `source` behind `flt` takes this route: a panel or rectangle parallel to S, unrotated and
    facing it, behind any filter profile or a pinhole; a disk or LED parallel to S behind any filter profile (the
    panels across the disk that hold a jump's image are corrected per sensor node, `_Axis.correct_jumps`)."""
    from filtercam.optics.forward import LED, LambertianDisk, LambertianRect, TexturedPanel
    if not isinstance(source, (TexturedPanel, LambertianRect, LambertianDisk, LED)):
        return False
    p = source.pose
    if tuple(p.normal) != (0.0, 0.0, -1.0) or not p.centre[2] > 0.0:
        return False
    if isinstance(source, (TexturedPanel, LambertianRect)):
        return p.rotation == 0.0  # behind a profile or a pinhole
    return flt.profile is not None


def _texture(source: Source) -> tuple[Array, bool]:
    """(radiance texels [rows, cols], linear interpolation?) of a panel or rectangle."""
    from filtercam.optics.forward import TexturedPanel
    if isinstance(source, TexturedPanel):
        tex = np.asarray(source.texture, dtype=np.float64)
        return source.scale * tex, source.interp == "linear"
    return np.full((1, 1), source.exitance / math.pi), False  # type: ignore[attr-defined]


def _low_rank(tex: Array) -> tuple[Array, Array]:
    """(U·Σ, V) of the texture's singular value decomposition tex = U·Σ·Vᵀ, cut to its numerical rank (singular
    values above max(shape)·ε of the largest, so tex is reproduced to rounding). The panel's image
    Σ_r c_r A_y,r · tex · A_x,rᵀ then meets the other factors in r × rank columns instead of r × (texel columns):
    1 per term for stripes, min(rows, columns) at most (docs/forward-model.md §8)."""
    u, s, vt = np.linalg.svd(tex, full_matrices=False)
    rank = int(np.count_nonzero(s > s[0] * max(tex.shape) * np.finfo(np.float64).eps))
    return u[:, :rank] * s[:rank], vt[:rank].T


def _frozen(a: Array) -> Array:
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=32)
def _gauss_legendre(n: int) -> tuple[Array, Array]:
    """The n-point Gauss–Legendre nodes and weights on [−1, 1] (read-only), cached: numpy computes them by an
    eigenvalue problem, 0.1 ms a call, several calls per image."""
    x, w = np.polynomial.legendre.leggauss(n)
    return _frozen(x), _frozen(w)


def _geometric_expansion(s_max: float, power: float, tol: float = LAGUERRE_TOL) -> tuple[Array, Array]:
    """(c_r, t_r) with (1 + s)^−power ≈ Σ c_r e^(−t_r s) to `tol` relative for 0 ≤ s ≤ s_max (read-only);
    Unsupported where no size in LAGUERRE_SIZES reaches it."""
    found = _expansion(s_max, power, tol)
    if found is None:
        raise Unsupported(f"the angular factor cannot be expanded for slopes² up to {s_max:.3g}")
    return found


@functools.lru_cache(maxsize=256)  # the same for every head of a scan (the slopes are relative to the head)
def _expansion(s_max: float, power: float, tol: float) -> tuple[Array, Array] | None:
    """Generalised Gauss–Laguerre nodes t_r of weight t^(power−1) e^−t (Golub–Welsch), c_r = (first eigenvector
    component)², of the smallest size that reaches `tol`, or None (cached too: an open aperture's reach
    fails the same way at every head)."""
    if power == 0.0:
        return _frozen(np.ones(1)), _frozen(np.zeros(1))
    s = np.linspace(0.0, max(s_max, 1e-12), 257)
    exact = (1.0 + s) ** -power
    alpha = power - 1.0
    for n in LAGUERRE_SIZES:
        k = np.arange(1, n)
        jacobi = np.diag(2.0 * np.arange(n) + alpha + 1.0) + np.diag(np.sqrt(k * (k + alpha)), 1) \
            + np.diag(np.sqrt(k * (k + alpha)), -1)
        t, vec = np.linalg.eigh(jacobi)
        c = vec[0] ** 2
        if float(np.max(np.abs(np.exp(-np.outer(s, t)) @ c / exact - 1.0))) <= tol:
            return _frozen(c), _frozen(t)
    return None


def _profile_pieces(linear: bool, n: int, half: float) -> Array:
    """The breaks of the 1D texel profiles on [−half, half]: texel edges, or (linear) the texel centres."""
    edges = np.linspace(-half, half, n + 1)
    if not linear:
        return edges
    return np.concatenate([[-half], 0.5 * (edges[:-1] + edges[1:]), [half]])


def _texel_weights(alpha: Array, linear: bool, n: int, half: float) -> tuple[Index, Index, Array, Array]:
    """For local coordinates alpha (inside the panel): texel indices i0, i1 and their weights w0, w1."""
    step = 2.0 * half / n
    f = (alpha + half) / step
    if not linear:
        i0 = np.clip(np.floor(f), 0, n - 1).astype(np.int64)
        return i0, i0, np.ones_like(alpha), np.zeros_like(alpha)
    g = np.clip(f - 0.5, 0.0, n - 1.0)  # position between texel centres, clamped in the outer half texels
    i0 = np.minimum(np.floor(g), n - 2).astype(np.int64)
    w1 = g - i0
    return i0, i0 + 1, 1.0 - w1, w1


def _piece_nodes(a: Array, b: Array, rule: Index, rules: tuple[tuple[int, bool], ...]) -> tuple[Array, Array, Index]:
    """Nodes, weights and piece index (ascending) on the pieces [a, b], piece i by rules[rule[i]] = (n, graded):
    n-point Gauss–Legendre, graded: in τ with x = a + (b − a)(3τ² − 2τ³), whose vanishing derivative at both ends
    turns an end where the integrand behaves like δ^(3/2) (a profile's jump meeting the disk's edge) into a smooth
    integrand (docs/forward-model.md §8)."""
    xs, ws, pieces = [], [], []
    for index, (n, graded) in enumerate(rules):
        which = np.flatnonzero(rule == index)
        gx, gw = _gauss_legendre(n)
        u, du = 0.5 * (1.0 + gx), 0.5 * gw
        if graded:
            u, du = 3.0 * u**2 - 2.0 * u**3, 6.0 * u * (1.0 - u) * du
        xs.append((a[which, None] + (b - a)[which, None] * u).ravel())
        ws.append(((b - a)[which, None] * du).ravel())
        pieces.append(np.repeat(which, n))
    piece = np.concatenate(pieces)
    by_piece = np.argsort(piece, kind="stable")
    return np.concatenate(xs)[by_piece], np.concatenate(ws)[by_piece], piece[by_piece]


def _nearest_kink_distance(sorted_kinks: Array, lo: Array, hi: Array) -> Array:
    """Distance from each interval [lo, hi] (a point where lo = hi) to the nearest of `sorted_kinks` outside it:
    the kink below lo or the one above hi, each clipped to the ends of the list (inf without kinks)."""
    k = sorted_kinks
    if k.size == 0:
        return np.full(np.shape(lo), np.inf)
    below = k[np.clip(np.searchsorted(k, lo), 1, k.size) - 1]
    above = k[np.clip(np.searchsorted(k, hi), 0, k.size - 1)]
    return np.asarray(np.minimum(np.abs(lo - below), np.abs(above - hi)))


def _ground_truth_rules(a: Array, b: Array, kinks: Array) -> Index:
    """The rule of each pixel piece of the ground truth (an index into GT_RULES): graded where it ends at a kink;
    2 nodes where it is shorter than GT_SHORT × its distance to the nearest kink (the image is analytic across a
    disk of that radius; measured on the bench's disk behind the box film: 8.5e-7 of the maximum against 8-node
    pieces everywhere, 3.7e-7 with GT_ORDER everywhere, docs/forward-model.md §8); GT_ORDER otherwise."""
    ends_at_kink = np.isin(a, kinks) | np.isin(b, kinks)
    short = (b - a) <= GT_SHORT * _nearest_kink_distance(np.sort(kinks), a, b)
    return np.where(ends_at_kink, 1, np.where(short, 2, 0)).astype(np.int64)


class _Axis:
    """One sensor axis of one head: the filter profile and the quadrature nodes of the pixels."""

    def __init__(self, n: int, pitch: float, head_c: float, h: float, profile: Any, kinks: Array | None,
                 pixel: str, sub_order: int) -> None:
        self.n, self.head_c, self.h, self.profile = n, head_c, h, profile
        self.knots = head_c + h * np.asarray(profile.breakpoints(), dtype=np.float64)
        self.jumps = _jumps(profile)  # unit spacing, as the profile's breakpoints
        edges = head_c + (np.arange(n + 1) - 0.5 * n) * pitch
        self.pitch, self.edges, self.kink_pos = pitch, edges, kinks
        self.near: Index | None = None  # pixels kept on their own nodes when the stencil is used
        self.n_sums = n  # rows the factors sum nodes into: the pixels, or (stencil) centres and near pixels
        if kinks is not None:  # ground truth: each pixel split exactly at the kinks of the 1D integrals
            br = np.unique(np.concatenate([edges, kinks[(kinks > edges[0]) & (kinks < edges[-1])]]))
            a, b = br[:-1], br[1:]
            pix = np.minimum(np.searchsorted(edges, 0.5 * (a + b)) - 1, n - 1).astype(np.int64)
            order = GT_ORDER
        elif pixel == "average":
            a, b, pix, order = edges[:-1], edges[1:], np.arange(n, dtype=np.int64), sub_order
        else:
            a, b, pix, order = edges[:-1], edges[1:], np.arange(n, dtype=np.int64), 0
        self.pieces = (a, b, pix)  # the pixels' pieces (ground truth: split at the kinks)
        if order:
            if kinks is not None:
                x, w, piece = _piece_nodes(a, b, _ground_truth_rules(a, b, kinks), GT_RULES)
            else:
                x, w, piece = _piece_nodes(a, b, np.zeros(a.size, dtype=np.int64), ((order, False),))
            self.q, self.qw, self.pix = x, w / pitch, pix[piece]
        else:
            self.q, self.qw, self.pix = 0.5 * (a + b), np.ones(n), pix
        self.margin = 2.5 * pitch if kinks is not None else 0.0  # the stencil's centres reach 2 pixels further out
        self.regular = kinks is None  # every pixel has the same number of nodes (pixel_average reshapes)

    def _node_span(self) -> Array:
        """The lowest and highest node q, widened by the stencil's reach."""
        return np.array([np.min(self.q) - self.margin, np.max(self.q) + self.margin])

    def support_reach(self) -> float:
        """The largest |q − x| over the nodes q (and the stencil's centres) and the points x of the filter's
        support."""
        return float(np.max(np.abs(self._node_span() - self.head_c))) + float(np.max(np.abs(self.knots - self.head_c)))

    def reach(self, kappa: float, centre: float, half: float) -> float:
        """The largest |q − x| the expansion must cover: over the nodes q (and the stencil's centres) and the points
        x inside the filter's support that see the emitter's extent centre ± half. x = (p + (κ−1)q)/κ, so
        |q − x| = |p − q|/κ is bounded by the emitter's extent as well as by the support's."""
        return min(self.support_reach(), (float(np.max(np.abs(centre - self._node_span()))) + half) / kappa)

    def centre_stencil(self, scale: float, entire: bool) -> None:
        """Ground truth on pixels at most scale/STENCIL_REACH wide, `scale` the shortest length over which the 1D
        integrals change (a filter piece seen from the sensor, the Gaussians' width): each pixel's average is
        Σ STENCIL[j]·f(centre + (j − 2)·pitch), 1 evaluation per pixel instead of GT_ORDER or more; pixels within
        2.5 pitches of a kink, and every pixel behind a profile with jumps, keep their split nodes
        (docs/forward-model.md §8). entire: the 1D integrals are entire functions between kinks (a panel's or a
        rectangle's: polynomial pieces times a Gaussian between limits linear in q), so those split pieces, at
        most scale/STENCIL_REACH long, take the 2-node rule (error ~ (1/STENCIL_REACH)⁴/4320 of the scale's
        fourth derivative) instead of GT_RULES, whose graded rule is for a disk's δ^(3/2) ends."""
        if self.kink_pos is None or self.pitch * STENCIL_REACH > scale or self.jumps.size:
            return
        n, p = self.n, self.pitch
        centres = self.edges[:-1] + 0.5 * p
        near = np.flatnonzero(_nearest_kink_distance(np.sort(self.kink_pos), centres, centres) < 2.5 * p)
        if entire:
            a, b, pix = self.pieces
            split = np.flatnonzero(np.isin(pix, near))
            q, qw, piece = _piece_nodes(a[split], b[split], np.zeros(split.size, dtype=np.int64), ((2, False),))
            q_near, qw_near, pix_near = q, qw / p, pix[split][piece]
        else:
            keep = np.isin(self.pix, near)
            q_near, qw_near, pix_near = self.q[keep], self.qw[keep], self.pix[keep]
        self.q = np.concatenate([self.edges[0] + (np.arange(-2, n + 2) + 0.5) * p, q_near])
        self.qw = np.concatenate([np.ones(n + 4), qw_near])
        self.pix = np.concatenate([np.arange(n + 4), n + 4 + np.searchsorted(near, pix_near)]).astype(np.int64)
        self.near, self.n_sums, self.regular = near, n + 4 + near.size, False

    def finish(self, sums: Array) -> Array:
        """The pixel averages (pixel, r, k) from the node sums (n_sums, r, k)."""
        if self.near is None:
            return sums
        n, f = self.n, sums
        out = np.multiply(f[2:n + 2], STENCIL[2])  # in place from here: fresh arrays of this size cost page faults
        tmp = np.add(f[1:n + 1], f[3:n + 3])
        tmp *= STENCIL[1]
        out += tmp
        np.add(f[:n], f[4:n + 4], out=tmp)
        tmp *= STENCIL[0]
        out += tmp
        out[self.near] = f[n + 4:]
        return np.asarray(out)

    def kinks(self, kappa: float, emitter_breaks: Array) -> Array:
        """Sensor positions where the preimage of an emitter break crosses a filter knot."""
        return ((kappa * self.knots[:, None] - emitter_breaks[None, :]) / (kappa - 1.0)).ravel()

    def weight(self, x: Array) -> Array:
        return np.asarray(self.profile.eval(((x - self.head_c) / self.h).ravel()), dtype=np.float64).reshape(x.shape)

    def pixel_average(self, values: Array) -> Array:
        """values (node, r, k) averaged over each pixel: (pixel, r, k)."""
        if self.q.size == self.n:  # one node per pixel (its centre): nothing to average
            return values
        weighted = self.qw[:, None, None] * values
        if self.regular:
            return np.asarray(weighted.reshape(self.n, -1, *values.shape[1:]).sum(axis=1))
        starts = np.searchsorted(self.pix, np.arange(self.n_sums))  # nodes are in pixel order
        return self.finish(np.asarray(np.add.reduceat(weighted, starts, axis=0)))

    def factor(self, chord: bool, kappa: float, d: float, t: Array, a: Array, b: Array, threads: int) -> Array:
        """A disk factor averaged over each pixel, (pixel, r, k), by the C library (filtercam/separable.h): the point
        factor (a, b = emitter positions p_k, weights w_k) or the chord factor (a, b = the intervals' ends)."""
        from filtercam import _core
        from filtercam.errors import UnsupportedError
        call = _core.sep_chord_factor if chord else _core.sep_point_factor
        try:
            return self.finish(np.asarray(call(self.profile, self.head_c, self.h, self.q, self.qw, self.pix,
                                               self.n_sums, kappa, d, t, np.ascontiguousarray(a),
                                               np.ascontiguousarray(b), threads)))
        except UnsupportedError as e:  # a filter piece far wider than the Gaussian's scale: too many table cells
            raise Unsupported(str(e)) from e

    def meets_knot(self, kappa: float, centre: float, radius: float, corrected: bool) -> bool:
        """Whether the image κx_k − (κ−1)q of a filter knot falls inside the disk's extent (centre ± radius) from
        one of this axis's nodes q (it moves linearly with q, so the ends of the nodes' range bound it). corrected:
        only the knots where the profile is continuous count (the panels that hold a jump's image are integrated
        exactly by `correct_jumps`, so a jump leaves the θ integrand of the other panels analytic)."""
        knots = self.knots
        if corrected:
            knots = knots[~np.isin(np.asarray(self.profile.breakpoints(), dtype=np.float64), self.jumps)]
        q = np.array([np.min(self.q), np.max(self.q)])
        image = kappa * knots[:, None] - (kappa - 1.0) * q[None, :]
        return bool(np.any((np.max(image, axis=1) > centre - radius) & (np.min(image, axis=1) < centre + radius)))

    def correct_jumps(self, factor: Array, kappa: float, d: float, t: Array, cx: float, radius: float,
                      edges: Array, nk: int, w_k: Array, threads: int) -> None:
        """Adds to the point factor (pixel, r, k) of the fixed θ rule across a disk (panels `edges`, `nk` Gauss
        nodes each, weights w_k) what it lacks where a jump of the profile falls inside a panel, by the C library
        (fc_sep_jump_correction). A jump at x_J is seen from the sensor node q at θ_J = asin((κx_J − (κ−1)q −
        c_x)/r), a position that moves with q. The panel P holding it gets product-integration weights: the chord
        factor C, smooth in θ across P, is replaced by its interpolant through P's nodes (Lagrange basis ℓ_k),
        ∫_P F·C dθ ≈ Σ_k C(θ_k) ∫_P F·ℓ_k dθ, with F the point factor's integrand (Φ′ · Gaussian · dx/dθ), which
        jumps at θ_J; ∫_P F·ℓ_k is integrated by FC_SEP_JUMP_NODES Gauss nodes on each side of every jump in P, so
        C is needed only where the factor has it (docs/forward-model.md §8)."""
        from filtercam import _core
        jumps = self.head_c + self.h * self.jumps
        if jumps.size:
            _core.sep_jump_correction(self.profile, self.head_c, self.h, self.q, self.qw, self.pix, kappa, d, t, cx,
                                      radius, edges, nk, np.ascontiguousarray(w_k), jumps, factor, threads)

    def texel_factor(self, linear: bool, ntex: int, half: float, centre: float, kappa: float, d: float, t: Array,
                     threads: int) -> Array:
        """A[pixel, r, i] of a panel's texel profiles u_i: nearest texels are intervals (the chord factor of their
        edges); bilinear ones are hat functions, integrated here."""
        if not linear:
            edges = centre + np.linspace(-half, half, ntex + 1)
            return self.factor(True, kappa, d, t, edges[:-1], edges[1:], threads)
        return self.pixel_average(self.hat_integrals(ntex, half, centre, kappa, d, t))

    def hat_integrals(self, ntex: int, half: float, centre: float, kappa: float, d: float, t: Array) -> Array:
        """A[node, r, i] = ∫ Φ′ · u_i(κx − (κ−1)q − centre) · e^(−t_r ((q − x)/d)²) dx for the bilinear texel
        profiles u_i (hats between texel centres, clamped in the outer half texels), cut at the filter knots and
        the preimages of the texel centres."""
        q = self.q
        pieces = _profile_pieces(True, ntex, half)
        moving = (pieces[None, :] + centre + (kappa - 1.0) * q[:, None]) / kappa
        br = np.sort(np.concatenate([np.broadcast_to(self.knots, (q.size, self.knots.size)), moving], axis=1), axis=1)
        lo_x = np.maximum(moving[:, :1], self.knots[0])
        br = np.clip(br, lo_x, np.maximum(lo_x, np.minimum(moving[:, -1:], self.knots[-1])))
        a, b = br[:, None, :-1], br[:, None, 1:]
        nk = ntex
        slot = np.arange(q.size)[:, None, None] * nk
        keep = b > a  # the non-empty pieces only
        a, b = np.broadcast_to(a, keep.shape)[keep], np.broadcast_to(b, keep.shape)[keep]
        slot = np.broadcast_to(slot, keep.shape)[keep]
        node = slot // nk
        gx, gw = _gauss_legendre(X_ORDER)
        x = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gx  # (piece, Gauss node)
        w = 0.5 * (b - a)[:, None] * gw * self.weight(x)
        qn = q[node][:, None]
        slope2 = ((qn - x) / d) ** 2
        j0 = j1 = np.broadcast_to(slot[:, None], x.shape)
        alpha = np.clip(kappa * x - (kappa - 1.0) * qn - centre, -half, half)
        i0, i1, w0, w1 = _texel_weights(alpha, True, ntex, half)
        j0, j1 = j0 + i0, j1 + i1
        w, w1 = w * w0, w * w1
        out = np.empty((q.size, t.size, nk))
        for r, tr in enumerate(t):
            g = np.exp(-tr * slope2)
            acc = np.bincount(j0.ravel(), (w * g).ravel(), q.size * nk)
            acc += np.bincount(j1.ravel(), (w1 * g).ravel(), q.size * nk)
            out[:, r] = acc.reshape(q.size, nk)
        return out


Factors = tuple[Array, Array]  # (left (height, m), right (width, m)): the image is left @ right.T


def _combine(left: Array, right: Array, weights: Array) -> Factors:
    """The factors of Σ_r Σ_k weights[r]·left[row, r, k]·right[col, r, k], stacked over the (r, k) index."""
    lw = left * weights[None, :, None]
    return lw.reshape(left.shape[0], -1), right.reshape(right.shape[0], -1)


def product(parts: list[tuple[float, Factors]]) -> Array:
    """Σ w·left @ right.T over the weighted factors of several leaves, as one matrix product (one BLAS call for
    a whole scene: small products are dominated by the call's own cost)."""
    if len(parts) == 1:  # one leaf: its factors as they are, without the copies of the concatenation
        (w, (left, right)), = parts
        out = np.asarray(left @ right.T)
        if w != 1.0:
            out *= w
        return out
    left = np.concatenate([w * f[0] for w, f in parts], axis=1)
    return np.asarray(left @ np.concatenate([f[1] for _, f in parts], axis=1).T)


def _pinhole_image(source: Source, head: Head, sensor: Sensor, pixel: str) -> Factors:
    """A panel behind a pinhole at (X, Y): E(Q) = G·L of the one ray, which meets the emitter at
    p = X + (X − Q)·z/d; pixel averages split exactly where a texel break's ray crosses the pixel."""
    tex, linear = _texture(source)
    cx, cy, cz = map(float, source.pose.centre)  # type: ignore[attr-defined]
    d = float(head.d)
    per_axis, reach = [], []
    for n, pitch, head_c, centre, half, ntex in (
            (sensor.width, sensor.pitch_x, head.x, cx, 0.5 * float(source.width), tex.shape[1]),  # type: ignore[attr-defined]
            (sensor.height, sensor.pitch_t, head.y, cy, 0.5 * float(source.height), tex.shape[0])):  # type: ignore[attr-defined]
        lin = linear and ntex > 1
        breaks = centre + _profile_pieces(lin, ntex, half)
        edges = head_c + (np.arange(n + 1) - 0.5 * n) * pitch
        kinks = head_c - (breaks - head_c) * d / cz  # where the ray through the pinhole crosses a texel break
        if pixel == "average":
            br = np.unique(np.concatenate([edges, kinks[(kinks > edges[0]) & (kinks < edges[-1])]]))
            a, b = br[:-1], br[1:]
            pix = np.minimum(np.searchsorted(edges, 0.5 * (a + b)) - 1, n - 1)
            gx, gw = _gauss_legendre(GT_ORDER)
            q = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gx).ravel()
            qw, pix = ((0.5 * (b - a)[:, None] * gw) / pitch).ravel(), np.repeat(pix, gx.size)
        else:
            q, qw, pix = 0.5 * (edges[:-1] + edges[1:]), np.ones(n), np.arange(n)
        alpha = head_c + (head_c - q) * cz / d - centre
        inside = (alpha >= -half) & (alpha < half)
        i0, i1, w0, w1 = _texel_weights(np.clip(alpha, -half, half), lin, ntex, half)
        weights, rows = np.zeros((q.size, ntex)), np.arange(q.size)
        weights[rows, i0] = w0 * inside
        if lin:  # i1 = i0 + 1: a different column of the same row
            weights[rows, i1] += w1 * inside
        per_axis.append((q, qw, pix, n, head_c, weights))
        reach.append(float(np.max(np.abs(q - head_c))))
    c, t = _geometric_expansion((reach[0] / d) ** 2 + (reach[1] / d) ** 2, 2.0)
    sides = []
    for q, qw, pix, n, head_c, weights in per_axis:
        values = weights[:, None, :] * np.exp(-t[None, :, None] * (((q - head_c) / d) ** 2)[:, None, None])
        starts = np.searchsorted(pix, np.arange(n))
        sides.append(np.add.reduceat(qw[:, None, None] * values, starts, axis=0))
    left, right = _low_rank(tex)
    return _combine(sides[1] @ left, sides[0] @ right, c / (d * d))


def image(source: Source, head: Head, flt: Filter, sensor: Sensor, *, pixel: str, sub_order: int,
          what: str, threads: int = 1) -> Factors:
    """The image (height, width) of one supported leaf — 'irradiance', 'gt_exact' or 'gt_approx' — as its factors
    (see `product`)."""
    from filtercam.optics.forward import LED, LambertianDisk
    if flt.scaling == "pinhole":
        return _pinhole_image(source, head, sensor, pixel)
    disk = isinstance(source, (LambertianDisk, LED))
    cx, cy, cz = map(float, source.pose.centre)  # type: ignore[attr-defined]
    d = float(head.d)
    kappa = (cz + d) / d
    prof_x = flt.profile
    assert prof_x is not None  # pinhole filters never take this route
    prof_y = flt.profile_y if flt.profile_y is not None else prof_x
    if disk:
        radius = float(source.radius)  # type: ignore[attr-defined]
        half_w = half_h = radius
    else:
        tex, linear = _texture(source)
        half_w, half_h = 0.5 * float(source.width), 0.5 * float(source.height)  # type: ignore[attr-defined]
    axes = []
    for n, pitch, head_c, centre, half, ntex, prof in (
            (sensor.width, sensor.pitch_x, head.x, cx, half_w, 1 if disk else tex.shape[1], prof_x),
            (sensor.height, sensor.pitch_t, head.y, cy, half_h, 1 if disk else tex.shape[0], prof_y)):
        kinks = None
        if what.startswith("gt_"):
            probe = _Axis(1, 1.0, head_c, head.h, prof, None, "centre", 1)
            kinks = probe.kinks(kappa, centre + _profile_pieces(not disk and linear and ntex > 1, ntex, half))
        axes.append(_Axis(n, float(pitch), float(head_c), float(head.h), prof, kinks, pixel, sub_order))
    ax_x, ax_y = axes
    # which leaves take the route is decided on the support's slopes, at LAGUERRE_TOL: filters far wider than the
    # emitter's view (open apertures, exact duals) are faster on the interpolated C route (§8)
    _geometric_expansion((ax_x.support_reach() / d) ** 2 + (ax_y.support_reach() / d) ** 2, _power(source, what))
    slope2 = (ax_x.reach(kappa, cx, half_w) / d) ** 2 + (ax_y.reach(kappa, cy, half_h) / d) ** 2
    c, t = _geometric_expansion(slope2, _power(source, what), LAGUERRE_TOL_DISK if disk else LAGUERRE_TOL)
    gauss_width = kappa * d / math.sqrt(float(np.max(t))) if float(np.max(t)) > 0.0 else math.inf
    for ax in axes:  # ground truth: the scale of the 1D integrals in the sensor position (a filter piece's image)
        ax.centre_stencil(min(gauss_width, float(np.min(np.diff(ax.knots))) * kappa / (kappa - 1.0)), not disk)
    scale = (1.0 if what == "gt_approx" else 1.0 / (d * d)) * (1.0 / head.h**2 if flt.scaling == "dual" else flt.kappa)
    if not disk:
        a_x, a_y = (ax.texel_factor(linear and ntex > 1, ntex, half, centre, kappa, d, t, threads)
                    for ax, ntex, half, centre in ((ax_x, tex.shape[1], half_w, cx), (ax_y, tex.shape[0], half_h, cy)))
        left, right = _low_rank(tex)
        return _combine(a_y @ left, a_x @ right, scale * c)
    if isinstance(source, LED):
        scale *= source.axial_intensity / (math.pi * radius**2) * MM2_PER_M2
    else:
        scale *= source.exitance / math.pi  # type: ignore[attr-defined]
    # fixed nodes across the disk: p_x = c_x + r sin θ (the chord's square-root ends become smooth in θ)
    # a filter knot's image inside the disk is a kink there (error ∝ panels^−2): more panels the more pieces it spans;
    # where no knot's image meets the disk from any node, the integrand is analytic in θ and few panels suffice (in x
    # only knots where the profile is continuous count: the chord factor integrates y's jumps into kinks, x's are
    # corrected per node)
    piece = float(np.min(np.diff(ax_x.knots))) * kappa
    kinked = ax_x.meets_knot(kappa, cx, radius, True) or ax_y.meets_knot(kappa, cy, radius, False)
    panels = DISK_PANELS * max(1, math.ceil(2.0 * radius / piece)) if kinked else DISK_PANELS_SMOOTH
    nodes = DISK_NODES if kinked else DISK_NODES_SMOOTH
    gx, gw = _gauss_legendre(nodes)
    edges = np.linspace(-0.5 * math.pi, 0.5 * math.pi, panels + 1)
    theta = (0.5 * (edges[:-1] + edges[1:])[:, None] + 0.5 * np.diff(edges)[:, None] * gx).ravel()
    p_x, chord = cx + radius * np.sin(theta), radius * np.cos(theta)
    w_k = (0.5 * np.diff(edges)[:, None] * gw).ravel() * chord / kappa  # dp_x = r cos θ dθ, dx = dp/κ
    a_x = ax_x.factor(False, kappa, d, t, p_x, w_k, threads)
    ax_x.correct_jumps(a_x, kappa, d, t, cx, radius, edges, nodes, w_k, threads)
    half = chord.size // 2  # the nodes are symmetric in θ: node k and node K−1−k have the same chord
    a_y = ax_y.factor(True, kappa, d, t, cy - chord[:half], cy + chord[:half], threads)
    return _combine(a_y, a_x[..., :half] + a_x[..., : half - 1 : -1], scale * c)
