# SPDX-License-Identifier: MIT
"""The separable forward model and ground truth (filtercam.optics.separable, the default route of panels and
rectangles parallel to S) against the exact per-pixel C model (image_tol = 0, order 8): textures nearest and
linear, dual and transmission filters, pixel centres, pixel averages, both ground-truth modes, sums, bad input."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("filtercam._core")

from filtercam.errors import InputError  # noqa: E402
from filtercam.optics import bases, forward, separable  # noqa: E402

HEAD = forward.Head(h=2.0, d=20.0, x=0.3, y=0.1)
SENSOR = forward.Sensor(14, 11, 0.3, 0.25)  # pixels wider than the shadow-line spacing: kinks inside pixels


def sources() -> list[forward.Source]:
    rng = np.random.default_rng(1)
    stripes = np.tile(0.5 + 0.5 * np.sign(np.sin(np.arange(16) * 2 * np.pi / 3.0)), (2, 1))
    return [forward.TexturedPanel(forward.Pose((0.3, -0.2, 60.0)), 10.0, 6.0, stripes, scale=200.0),
            forward.TexturedPanel(forward.Pose((0.3, -0.2, 40.0)), 8.0, 6.0, rng.uniform(0, 1, (3, 4)), scale=50.0,
                                  interp="linear"),
            forward.LambertianRect(forward.Pose((0.5, 0.2, 30.0)), 3.0, 2.0, 500.0)]


def filters() -> list[forward.Filter]:
    dual, _ = bases.dual("hat", kind="compact", half_width=2.0, degree=1, refine=2)
    return [forward.Filter.dual(dual), forward.Filter.transmission(bases.basis("box"))]


def close(fast: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(fast - ref).max() / np.abs(ref).max())


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_irradiance_matches_exact_model(pixel: str) -> None:
    for src in sources():
        for flt in filters():
            assert separable.supported(src, flt)
            fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel)  # type: ignore[arg-type]
            ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, order=8, image_tol=0.0)  # type: ignore[arg-type]
            assert close(fast, ref) <= 1e-12


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_ground_truth_matches_independent_route(mode: str) -> None:
    for src in sources()[::2]:
        flt = filters()[0]
        fast = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-9


def test_sum_splits_between_routes() -> None:
    panel, _, rect = sources()
    tilted = forward.LambertianRect(forward.Pose((0.0, 0.0, 30.0), (0.1, 0.0, -1.0)), 3.0, 2.0, 500.0)
    assert not separable.supported(tilted, filters()[0])
    flt = filters()[0]
    scene = panel + 0.5 * rect - 0.25 * tilted
    fast = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average")
    ref = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average", order=8, image_tol=0.0)
    assert close(fast, ref) <= 1e-5  # the tilted part goes through the interpolated C route (image_tol 1e-5)


def test_bad_input_is_refused_as_by_the_c_model() -> None:
    panel = sources()[0]
    with pytest.raises(InputError):
        forward.irradiance(panel, HEAD, forward.Filter.transmission(bases.basis("box"), kappa=2.0), SENSOR)
    with pytest.raises(InputError):
        forward.irradiance(panel, forward.Head(h=2.0, d=-1.0), filters()[0], SENSOR)


def round_sources() -> list[forward.Source]:
    return [forward.LED.from_flux(forward.Pose((2.0, -1.0, 55.0)), radius=0.5, exponent=3.0, flux_w=0.05),
            forward.LED(forward.Pose((0.2, 0.4, 30.0)), 1.5, 5.0, 0.5),
            forward.LambertianDisk(forward.Pose((-0.5, 0.3, 40.0)), 3.0, 1000.0)]


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_disks_and_leds_match_exact_model(pixel: str) -> None:
    flt = filters()[0]
    for src in round_sources():
        assert separable.supported(src, flt)
        fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2)  # type: ignore[arg-type]
        ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2, order=8,  # type: ignore[arg-type]
                                 image_tol=0.0)
        assert close(fast, ref) <= 1e-4  # the fixed quadrature across the disk (docs/forward-model.md §8)


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_disk_ground_truth_matches_independent_route(mode: str) -> None:
    flt = filters()[0]
    for src in round_sources()[:2]:
        fast = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-4


def jump_filters() -> list[forward.Filter]:
    """Profiles with jumps: the box film (at both ends of its support), a film of three linear pieces with jumps
    between them and at both ends, and the box across x with the (continuous) hat along y."""
    from filtercam import _core
    steps = _core.filter_from_pieces(-0.75, 0.5, np.array([[0.3, 0.4], [1.0, -0.3], [0.2, 0.5]]))
    return [filters()[1], forward.Filter.transmission(steps, kappa=0.9),
            forward.Filter.transmission(bases.basis("box"), profile_y=bases.basis("hat"))]


def jump_sources() -> list[forward.Source]:
    """The round sources, and a disk so large and close that its image is cut by the filter's edges inside the
    sensor on every side (the disk partly outside the filter's preimage)."""
    return [*round_sources(), forward.LambertianDisk(forward.Pose((1.1, -0.6, 12.0)), 2.5, 800.0)]


def test_profile_jumps_are_found_from_the_coefficients() -> None:
    box, steps, _ = (f.profile for f in jump_filters())
    assert np.array_equal(separable._jumps(box), [-0.5, 0.5])
    assert np.array_equal(separable._jumps(steps), [-0.75, -0.25, 0.25, 0.75])
    assert separable._jumps(filters()[0].profile).size == 0  # the compact hat dual is continuous


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_disks_and_leds_behind_jumps_match_exact_model(pixel: str) -> None:
    """The fixed θ rule with the jump panels corrected (docs/forward-model.md §8) against the exact C model; the
    uncorrected rule errs by about 1e-2 here (the jump's preimage moves across the fixed nodes with Q_x)."""
    for flt in jump_filters():
        for src in jump_sources():
            assert separable.supported(src, flt)
            fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2)  # type: ignore[arg-type]
            ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel=pixel, sub_order=2, order=8,  # type: ignore[arg-type]
                                     image_tol=0.0)
            assert close(fast, ref) <= 1e-4


def test_disk_behind_a_box_film_across_poses_and_pixel_sizes() -> None:
    """Off-axis heads, a head whose film's edge images cross the disk at the sensor's centre, and pixels of 20 µm
    to 0.5 mm (from far below to above the penumbra's width)."""
    box = jump_filters()[0]
    disk = forward.LambertianDisk(forward.Pose((0.4, -0.3, 35.0)), 1.2, 1000.0)
    for head, sensor in ((forward.Head(h=2.0, d=20.0, x=-1.3, y=0.8), forward.Sensor(12, 9, 0.5)),
                         (forward.Head(h=3.0, d=25.0, x=2.1, y=-1.7), forward.Sensor(16, 12, 0.02, 0.03)),
                         (forward.Head(h=1.5, d=15.0, x=0.9, y=0.6), forward.Sensor(10, 10, 0.12))):
        for pixel in ("centre", "average"):
            fast = forward.irradiance(disk, head, box, sensor, pixel=pixel, sub_order=2)  # type: ignore[arg-type]
            ref = forward.irradiance(disk, head, box, sensor, pixel=pixel, sub_order=2, order=8,  # type: ignore[arg-type]
                                     image_tol=0.0)
            assert close(fast, ref) <= 1e-4


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_disk_ground_truth_behind_jumps_matches_independent_route(mode: str) -> None:
    """Pixels cut exactly at the kinks, the pieces that end at one graded (docs/forward-model.md §8)."""
    for flt in jump_filters()[:2]:
        for src in round_sources()[:2]:
            fast = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode)  # type: ignore[arg-type]
            ref = forward.ground_truth(src, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
            assert close(fast, ref) <= 1e-4


def test_ground_truth_of_fine_pixels_across_a_kink() -> None:
    """10 µm pixels over 3 mm with the kink where the film's edge image leaves the LED at the sensor's centre: the
    pixel pieces take all three rules (graded at the kink, 2 nodes far from it, 4 between) and agree with the
    independent route far inside the route's 1e-4 (measured 1.1e-8)."""
    led, box = round_sources()[1], jump_filters()[0]
    head, sensor = forward.Head(h=2.0, d=20.0, x=1.2, y=0.1), forward.Sensor(300, 2, 0.01)
    assert box.profile is not None
    probe = separable._Axis(1, 1.0, head.x, head.h, box.profile, None, "centre", 1)
    edges = head.x + (np.arange(301) - 150) * 0.01
    kinks = probe.kinks(2.5, np.array([0.2 - 1.5, 0.2 + 1.5]))
    br = np.unique(np.concatenate([edges, kinks[(kinks > edges[0]) & (kinks < edges[-1])]]))
    assert set(separable._ground_truth_rules(br[:-1], br[1:], kinks)) == {0, 1, 2}
    for mode in ("exact", "approx"):
        fast = forward.ground_truth(led, head, box, sensor, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(led, head, box, sensor, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-6


def test_panel_ground_truth_of_fine_pixels() -> None:
    """Panels and rectangles behind the dual and the box film, 10 µm pixels (most pieces far from every kink take
    the 2-node rule): still exact to rounding against the independent route (measured ≤ 9e-14)."""
    head, sensor = forward.Head(h=2.0, d=20.0, x=1.2, y=0.1), forward.Sensor(300, 2, 0.01)
    for src in sources()[::2]:
        for flt in filters():
            fast = forward.ground_truth(src, head, flt, sensor)
            ref = forward.ground_truth(src, head, flt, sensor, order=8, image_tol=0.0)
            assert close(fast, ref) <= 1e-9


def test_a_disk_no_knot_image_meets_takes_few_panels() -> None:
    """An LED behind an 8 mm open aperture (the demo's open film), seen from sensor points none of whose aperture
    edges' images reach it: the integrand in θ is analytic and DISK_PANELS_SMOOTH panels reach the exact model to
    rounding of its order-8 quadrature (measured 2e-10)."""
    led = forward.LED.from_flux(forward.Pose((2.0, -1.0, 35.0)), radius=0.5, exponent=3.0, flux_w=0.05)
    aperture = forward.Filter.open(8.0, 2.0)
    head, sensor = forward.Head(h=2.0, d=20.0, x=1.0, y=-1.0), forward.Sensor(64, 48, 0.075)
    assert aperture.profile is not None
    for centre, axis in ((2.0, separable._Axis(64, 0.075, 1.0, 2.0, aperture.profile, None, "average", 2)),
                         (-1.0, separable._Axis(48, 0.075, -1.0, 2.0, aperture.profile, None, "average", 2))):
        assert not axis.meets_knot(2.75, centre, 0.5, False)
    fast = forward.irradiance(led, head, aperture, sensor, pixel="average", sub_order=2)
    ref = forward.irradiance(led, head, aperture, sensor, pixel="average", sub_order=2, order=8, image_tol=0.0)
    assert close(fast, ref) <= 1e-8


def test_a_disk_only_jump_images_meet_takes_few_panels() -> None:
    """The bench's LED behind a box film: only the film's x edges (jumps) have images on it, so the θ integrand
    is analytic outside the corrected jump panels and DISK_PANELS_SMOOTH panels reach the exact model (measured
    at 1e-7 of the maximum on the full 640×480 sensor)."""
    led = forward.LED(forward.Pose((2.0, -1.0, 35.0)), 0.5, 3.0, 0.02)
    box = forward.Filter.transmission(bases.basis("box"))
    head, sensor = forward.Head(h=4.0, d=30.0), forward.Sensor(32, 24, 0.2)
    assert box.profile is not None
    ax_x = separable._Axis(32, 0.2, 0.0, 4.0, box.profile, None, "average", 2)
    ax_y = separable._Axis(24, 0.2, 0.0, 4.0, box.profile, None, "average", 2)
    kappa = 65.0 / 30.0
    assert ax_x.meets_knot(kappa, 2.0, 0.5, False) and not ax_x.meets_knot(kappa, 2.0, 0.5, True)
    assert not ax_y.meets_knot(kappa, -1.0, 0.5, False)
    fast = forward.irradiance(led, head, box, sensor, pixel="average", sub_order=2)
    ref = forward.irradiance(led, head, box, sensor, pixel="average", sub_order=2, order=8, image_tol=0.0)
    assert close(fast, ref) <= 1e-6


def test_tilted_leds_keep_the_exact_route() -> None:
    tilted = forward.LED(forward.Pose((0.2, 0.4, 30.0), (0.1, 0.0, -1.0)), 1.5, 5.0, 0.5)
    assert not separable.supported(tilted, filters()[0])


@pytest.mark.parametrize("pixel", ["centre", "average"])
def test_panels_behind_a_pinhole_match_exact_model(pixel: str) -> None:
    pinhole = forward.Filter.pinhole()
    for src in sources():
        assert separable.supported(src, pinhole)
        fast = forward.irradiance(src, HEAD, pinhole, SENSOR, pixel=pixel)  # type: ignore[arg-type]
        ref = forward.irradiance(src, HEAD, pinhole, SENSOR, pixel=pixel, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= 1e-12
    assert not separable.supported(round_sources()[0], pinhole)
    with pytest.raises(InputError):  # the C library refuses a pinhole ground truth; so does the fast route
        forward.ground_truth(sources()[0], HEAD, pinhole, SENSOR)


def test_a_texture_meets_the_product_in_its_rank() -> None:
    """The panel's factors go to the product through the texture's rank factorisation (separable._low_rank): it
    reproduces the texture to rounding with rank columns (1 for stripes, none for a blank texture), and the image
    of a stripe panel (rank 1) takes half the columns of a random one of the same shape (rank 2), each against the
    exact model, behind a profile and behind a pinhole."""
    rng = np.random.default_rng(4)
    stripes = sources()[0].texture  # type: ignore[attr-defined]
    for tex, rank in ((stripes, 1), (rng.uniform(0, 1, (3, 4)), 3), (rng.uniform(0, 1, (7, 2)), 2),
                      (np.zeros((2, 5)), 0)):
        left, right = separable._low_rank(np.asarray(tex, dtype=np.float64))
        assert left.shape == (tex.shape[0], rank) and right.shape == (tex.shape[1], rank)
        assert np.abs(left @ right.T - tex).max() <= 1e-14 * max(1.0, float(np.abs(tex).max()))
    striped = sources()[0]
    noisy = forward.TexturedPanel(striped.pose, 10.0, 6.0, rng.uniform(0, 1, stripes.shape), scale=200.0)
    for flt in (filters()[0], forward.Filter.pinhole()):
        widths = []
        for src in (striped, noisy):
            left, right = separable.image(src, HEAD, flt, SENSOR, pixel="average", sub_order=3, what="irradiance")
            widths.append(left.shape[1])
            fast = forward.irradiance(src, HEAD, flt, SENSOR, pixel="average")
            ref = forward.irradiance(src, HEAD, flt, SENSOR, pixel="average", order=8, image_tol=0.0)
            assert close(fast, ref) <= 1e-12
        assert 2 * widths[0] == widths[1]


def axis_nodes(pixels: int, pitch: float, per_pixel: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes of `pixels` pixels (q, weights summing to 1 per pixel, pixel index)."""
    gx, gw = np.polynomial.legendre.leggauss(per_pixel)
    left = (np.arange(pixels) - 0.5 * pixels) * pitch
    q = (left[:, None] + 0.5 * pitch * (1.0 + gx)).ravel()
    return q, np.tile(0.5 * gw, pixels), np.repeat(np.arange(pixels, dtype=np.int64), per_pixel)


def test_chord_factor_matches_a_fine_quadrature() -> None:
    """C[pix, r, k] against 8-point Gauss on 200 cells of every filter piece the interval's preimage covers:
    intervals inside, across the support's edge, outside it, covering it and empty, behind a dual and behind a
    wide open aperture (whose one piece the C library cuts into many table cells)."""
    from filtercam import _core
    kappa, d, centre, h = 2.5, 20.0, 0.3, 2.0
    t = np.array([0.0, 0.7, 4.0, 19.0])
    lo, hi = np.array([-1.0, -9.0, 30.0, -60.0, 0.5]), np.array([2.0, -2.0, 40.0, 60.0, 0.5])
    q, qw, pix = axis_nodes(5, 0.4, 3)
    gx, gw = np.polynomial.legendre.leggauss(8)
    for dual, profile in ((True, filters()[0].profile), (False, forward.Filter.open(40.0, h).profile)):
        assert profile is not None
        got = _core.sep_chord_factor(profile, centre, h, q, qw, pix, 5, kappa, d, t, lo, hi, 2)
        knots = centre + h * np.asarray(profile.breakpoints())
        ref = np.zeros_like(got)
        for i in range(q.size):
            for k in range(lo.size):
                x_lo, x_hi = (lo[k] + (kappa - 1.0) * q[i]) / kappa, (hi[k] + (kappa - 1.0) * q[i]) / kappa
                for a, b in zip(knots[:-1], knots[1:]):
                    if min(b, x_hi) > max(a, x_lo):
                        cells = np.linspace(max(a, x_lo), min(b, x_hi), 201)
                        x = (0.5 * (cells[:-1] + cells[1:])[:, None] + 0.5 * np.diff(cells)[:, None] * gx).ravel()
                        wx = (0.5 * np.diff(cells)[:, None] * gw).ravel() * profile.eval((x - centre) / h)
                        ref[pix[i], :, k] += qw[i] * (np.exp(-t[:, None] * ((q[i] - x) / d) ** 2) @ wx)
        assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
        assert np.all(got[:, :, 4] == 0.0) and (not dual or np.all(got[:, :, 2] == 0.0))  # empty; outside the dual


def test_point_factor_is_the_pixel_average_of_the_integrand() -> None:
    from filtercam import _core
    profile = filters()[0].profile
    assert profile is not None
    kappa, d, centre, h = 1.8, 25.0, -0.2, 2.0
    t = np.array([0.0, 3.0, 11.0])
    p, w = np.linspace(-6.0, 6.0, 13), np.linspace(0.5, 1.5, 13)
    q, qw, pix = axis_nodes(4, 0.5, 2)
    got = _core.sep_point_factor(profile, centre, h, q, qw, pix, 4, kappa, d, t, p, w, 1)
    x = (p[None, :] + (kappa - 1.0) * q[:, None]) / kappa
    each = w * profile.eval((x - centre) / h) * np.exp(-t[:, None, None] * ((q[:, None] - x) / d) ** 2)  # (r, q, k)
    ref = np.stack([np.bincount(pix, qw * each[r, :, k], 4) for r in range(t.size) for k in range(p.size)], axis=1)
    assert np.allclose(got, ref.reshape(4, t.size, p.size), rtol=0.0, atol=1e-14 * np.abs(ref).max())


def numpy_jump_correction(axis: separable._Axis, factor: np.ndarray, kappa: float, d: float, t: np.ndarray,
                          cx: float, radius: float, edges: np.ndarray, nk: int, w_k: np.ndarray) -> None:
    """The jump correction as numpy computed it before fc_sep_jump_correction (the reference of the C library)."""
    jumps = axis.head_c + axis.h * separable._jumps(axis.profile)
    q = axis.q
    sine = (kappa * jumps[None, :] - (kappa - 1.0) * q[:, None] - cx) / radius  # (node, jump)
    theta = np.arcsin(np.clip(sine, -1.0, 1.0))
    panel = np.clip(np.searchsorted(edges, theta) - 1, 0, edges.size - 2)
    inside = np.abs(sine) < 1.0
    earlier = np.arange(jumps.size)[None, :] < np.arange(jumps.size)[:, None]
    first = inside & ~np.any(inside[:, None, :] & (panel[:, None, :] == panel[:, :, None]) & earlier, axis=2)
    node, jump = np.nonzero(first)
    pan = panel[node, jump]
    lo, hi = edges[pan], edges[pan + 1]
    br = np.concatenate([lo[:, None], np.sort(np.clip(theta[node], lo[:, None], hi[:, None]), axis=1), hi[:, None]],
                        axis=1)
    gx, gw = np.polynomial.legendre.leggauss(6)
    a, b = br[:, :-1, None], br[:, 1:, None]
    th = (0.5 * (a + b) + 0.5 * (b - a) * gx).reshape(node.size, -1)
    wt = (0.5 * (b - a) * gw).reshape(node.size, -1)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    tau = (th - mid[:, None]) / half[:, None]
    px, _ = np.polynomial.legendre.leggauss(nk)
    lagrange = np.stack([np.prod([(tau - px[m]) / (px[k] - px[m]) for m in range(nk) if m != k], axis=0)
                         for k in range(nk)], axis=-1)
    qn = q[node][:, None]

    def integrand(angle: np.ndarray, weight: np.ndarray) -> np.ndarray:
        x = (cx + radius * np.sin(angle) + (kappa - 1.0) * qn) / kappa
        return (weight * axis.weight(x))[:, None, :] * np.exp(-t[None, :, None] * (((qn - x) / d) ** 2)[:, None, :])

    exact = integrand(th, wt * radius * np.cos(th) / kappa) @ lagrange
    fixed = integrand(mid[:, None] + half[:, None] * px, w_k.reshape(-1, nk)[pan])
    delta = axis.qw[node][:, None, None] * (exact - fixed)
    per_panel = factor.reshape(axis.n, t.size, edges.size - 1, nk)
    np.add.at(per_panel, (axis.pix[node], slice(None), pan), delta)


def test_jump_correction_matches_numpy() -> None:
    """fc_sep_jump_correction against the numpy it replaces: a box film (two jumps) and a staircase (four, two of
    them in one panel from some nodes), 2 and 4 nodes per panel, pixel averages, one thread and three."""
    from filtercam import _core
    steps = _core.filter_from_pieces(-1.0, 0.5, np.array([[1.0], [0.4], [0.9], [0.2]]))
    kappa, d, cx, radius = 2.2, 25.0, 0.4, 3.0
    t = np.array([0.0, 1.5, 7.0])
    for profile in (bases.basis("box"), steps):
        axis = separable._Axis(23, 0.15, 0.2, 2.0, profile, None, "average", 3)
        for nk, panels in ((2, 16), (4, 8)):
            edges = np.linspace(-0.5 * np.pi, 0.5 * np.pi, panels + 1)
            gx, gw = np.polynomial.legendre.leggauss(nk)
            theta = (0.5 * (edges[:-1] + edges[1:])[:, None] + 0.5 * np.diff(edges)[:, None] * gx).ravel()
            w_k = (0.5 * np.diff(edges)[:, None] * gw).ravel() * radius * np.cos(theta) / kappa
            plain = axis.factor(False, kappa, d, t, cx + radius * np.sin(theta), w_k, 1)
            ref = plain.copy()
            numpy_jump_correction(axis, ref, kappa, d, t, cx, radius, edges, nk, w_k)
            assert np.abs(ref - plain).max() > 1e-3 * np.abs(plain).max()  # the correction is not negligible
            for threads in (1, 3):
                got = plain.copy()
                axis.correct_jumps(got, kappa, d, t, cx, radius, edges, nk, w_k, threads)
                assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()


def test_jump_correction_refuses_bad_input() -> None:
    from filtercam import _core
    profile = bases.basis("box")
    q, qw, pix = axis_nodes(3, 0.1, 2)
    t, edges, jumps = np.array([1.0]), np.linspace(-1.5, 1.5, 3), np.array([-1.0, 1.0])
    factor = np.zeros((3, 1, 4))
    args = (profile, 0.0, 2.0, q, qw, pix, 2.0, 20.0, t, 0.0, 1.0)
    with pytest.raises(InputError):  # panel edges not ascending
        _core.sep_jump_correction(*args, edges[::-1].copy(), 2, np.ones(4), jumps, factor, 1)
    with pytest.raises(InputError):  # more nodes per panel than FC_SEP_MAX_PANEL_NODES
        _core.sep_jump_correction(*args, edges, 9, np.ones(18), jumps, np.zeros((3, 1, 18)), 1)
    with pytest.raises(InputError):  # weights not (panels × nodes)
        _core.sep_jump_correction(*args, edges, 2, np.ones(3), jumps, factor, 1)
    with pytest.raises(InputError):  # a factor of another size
        _core.sep_jump_correction(*args, edges, 2, np.ones(4), jumps, np.zeros((3, 2, 4)), 1)


def test_disk_factors_do_not_depend_on_the_thread_count() -> None:
    from filtercam import _core
    profile = filters()[0].profile
    q, qw, pix = axis_nodes(37, 0.1, 3)
    args = (profile, 0.1, 2.0, q, qw, pix, 37, 2.0, 20.0, np.array([0.5, 2.0]), np.linspace(-3, 1, 9),
            np.linspace(-1, 3, 9))
    for call in (_core.sep_point_factor, _core.sep_chord_factor):
        assert np.array_equal(call(*args, 1), call(*args, 3))


def test_disk_factors_of_every_lane_count_agree() -> None:
    """The point and chord kernels take 4 positions (interval ends) at once, the last lanes padded: every count
    1…9 of a set that spans several table cells and filter pieces gives the same columns as the whole set (up to
    the rounding of tables that start elsewhere)."""
    from filtercam import _core
    profile = filters()[0].profile
    q, qw, pix = axis_nodes(7, 0.3, 3)
    t = np.array([0.0, 2.0, 15.0])
    p, w = np.linspace(-5.0, 4.0, 9), np.linspace(0.5, 1.3, 9)
    lo, hi = np.linspace(-6.0, 1.0, 9), np.linspace(-2.0, 5.0, 9)
    for call, a, b in ((_core.sep_point_factor, p, w), (_core.sep_chord_factor, lo, hi)):
        whole = call(profile, 0.1, 2.0, q, qw, pix, 7, 2.0, 20.0, t, a, b, 2)
        assert np.abs(whole).max() > 0.0
        for n in range(1, 10):
            part = call(profile, 0.1, 2.0, q, qw, pix, 7, 2.0, 20.0, t, a[-n:].copy(), b[-n:].copy(), 2)
            assert np.abs(part - whole[:, :, -n:]).max() <= 1e-13 * np.abs(whole).max()


def test_gauss_legendre_rules_are_cached_read_only() -> None:
    """The cached rules are numpy's, shared between calls, and cannot be changed by a caller."""
    for n in (2, 4, 8):
        x, w = separable._gauss_legendre(n)
        ref_x, ref_w = np.polynomial.legendre.leggauss(n)
        assert np.array_equal(x, ref_x) and np.array_equal(w, ref_w)
        assert separable._gauss_legendre(n)[0] is x
        with pytest.raises(ValueError):
            x[0] = 0.0


def test_contiguous_intervals_share_their_ends() -> None:
    """The chord kernel evaluates the antiderivative once at each shared end of contiguous intervals (a panel's
    texels, b[k] = a[k + 1]): the same bits as the same intervals in reverse order (not contiguous: both ends
    each), for 2…10 intervals (every lane padding), an empty one among them, one thread and two."""
    from filtercam import _core
    profile = filters()[0].profile
    q, qw, pix = axis_nodes(7, 0.3, 3)
    t = np.array([0.0, 2.0, 15.0])
    for n in range(2, 11):
        edges = np.linspace(-6.0, 5.0, n + 1)
        if n == 6:
            edges[3] = edges[2]  # an empty texel
        for threads in (1, 2):
            shared = _core.sep_chord_factor(profile, 0.1, 2.0, q, qw, pix, 7, 2.0, 20.0, t, edges[:-1].copy(),
                                            edges[1:].copy(), threads)
            apart = _core.sep_chord_factor(profile, 0.1, 2.0, q, qw, pix, 7, 2.0, 20.0, t, edges[-2::-1].copy(),
                                           edges[:0:-1].copy(), threads)
            assert np.abs(shared).max() > 0.0
            assert np.array_equal(shared, apart[:, :, ::-1])


def test_the_expansion_covers_every_ray_that_counts() -> None:
    """_Axis.reach bounds |q − x| over the nodes q and the points x inside the filter's support whose ray meets the
    emitter (brute force on a grid of 1 µm), and for the bench's 8 mm disk, where the emitter's bound is the
    smaller, it is tight: 3.7 mm, where the support-only bound of main is 5.2 mm behind the box film (7.2 mm behind
    the bench's bell dual), which took 5–6 terms of the expansion instead of 3."""
    box = bases.basis("box")
    for n, pitch, head_c, h, centre, half, kappa, tight in ((640, 0.01, 0.0, 4.0, 1.0, 8.0, 100.0 / 30.0, True),
                                                             (40, 0.05, 0.5, 2.0, -0.3, 0.5, 2.2, False),
                                                             (30, 0.2, -1.0, 1.0, 4.0, 20.0, 1.5, False)):
        axis = separable._Axis(n, pitch, head_c, h, box, None, "centre", 1)
        x = np.arange(axis.knots[0], axis.knots[-1] + 5e-4, 1e-3)
        q = axis.q[:: max(1, n // 64), None]
        seen = np.abs(kappa * x[None, :] - (kappa - 1.0) * q - centre) <= half  # p = κx − (κ−1)q on the emitter
        brute = float(np.max(np.where(seen, np.abs(q - x[None, :]), 0.0)))
        reach = axis.reach(kappa, centre, half)
        support = axis.support_reach()
        assert brute <= reach <= support
        assert not tight or (reach <= brute + 2e-3 and reach < 0.75 * support)


def test_filters_far_wider_than_the_emitters_view_keep_the_c_route() -> None:
    """The bench's open aperture and the hat's exact dual: the route is decided on the support's slopes (as before
    _Axis.reach), so these stay on the interpolated C route, which is faster for them (docs/forward-model.md §8)."""
    hat_exact, _ = bases.dual("hat")
    head, sensor = forward.Head(h=4.0, d=30.0), forward.Sensor(64, 48, 0.1)
    disk = forward.LambertianDisk(forward.Pose((1.0, -2.0, 70.0)), 8.0, 1000.0)
    for flt in (forward.Filter.open(4000.0, head.h), forward.Filter.dual(hat_exact)):
        with pytest.raises(separable.Unsupported):
            separable.image(disk, head, flt, sensor, pixel="centre", sub_order=1, what="irradiance")
    bell, _ = bases.dual("bell", kind="compact", half_width=1.0, degree=1, refine=2)
    left, right = separable.image(disk, head, forward.Filter.dual(bell), sensor, pixel="centre", sub_order=1,
                                  what="irradiance")
    assert left.shape[1] == right.shape[1] == 3 * 168  # 3 terms of the expansion × 168 folded θ nodes


def test_disk_factors_refuse_bad_input() -> None:
    from filtercam import _core
    profile = filters()[0].profile
    q, qw, pix = axis_nodes(3, 0.1, 2)
    t, lo, hi = np.array([1.0]), np.array([0.0]), np.array([1.0])
    with pytest.raises(InputError):  # κ ≤ 1: the emitter would not lie above S
        _core.sep_chord_factor(profile, 0.0, 2.0, q, qw, pix, 3, 1.0, 20.0, t, lo, hi, 1)
    with pytest.raises(InputError):  # an interval with its ends swapped
        _core.sep_chord_factor(profile, 0.0, 2.0, q, qw, pix, 3, 2.0, 20.0, t, hi, lo, 1)
    with pytest.raises(InputError):  # a node outside the pixels
        _core.sep_point_factor(profile, 0.0, 2.0, q, qw, pix + 1, 3, 2.0, 20.0, t, lo, hi, 1)
    with pytest.raises(InputError):  # arrays of different lengths
        _core.sep_point_factor(profile, 0.0, 2.0, q, qw[:-1], pix, 3, 2.0, 20.0, t, lo, hi, 1)


@pytest.mark.parametrize("what", ["irradiance", "gt_exact", "gt_approx"])
def test_a_scene_of_every_separable_leaf_matches_the_exact_model(what: str) -> None:
    """A nearest panel, a rectangle and an LED in one sum (for the irradiance also a bilinear panel and a disk,
    whose exact ground truths take tens of seconds at order 8): their factors go into one matrix product
    (separable.product); pixel averages, against the exact C model at order 8."""
    flt = filters()[0]
    scene = sources()[0] + sources()[2] + 2.0 * round_sources()[0]
    if what == "irradiance":
        scene = scene + 0.5 * sources()[1] + round_sources()[2]
    assert all(separable.supported(s, flt) for _, s in scene.terms())
    if what == "irradiance":
        fast = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average", sub_order=2)
        ref = forward.irradiance(scene, HEAD, flt, SENSOR, pixel="average", sub_order=2, order=8, image_tol=0.0)
    else:
        mode = "exact" if what == "gt_exact" else "approx"
        fast = forward.ground_truth(scene, HEAD, flt, SENSOR, mode=mode)
        ref = forward.ground_truth(scene, HEAD, flt, SENSOR, mode=mode, order=8, image_tol=0.0)
    assert close(fast, ref) <= 1e-4


def test_small_pixels_are_averaged_from_centre_values() -> None:
    """The stencil (STENCIL, exact for degree ≤ 5) gives each pixel's average from five centre values; the pixels
    within 2.5 pitches of a kink keep their split nodes. Against the closed-form averages of exp(0.7q) plus a kink
    |q − k| at k: pixels of 10 µm, the kink inside one pixel."""
    dual, _ = bases.dual("hat", kind="compact", half_width=2.0, degree=1, refine=2)
    kink = 0.10337
    ax = separable._Axis(200, 0.01, 0.1, 2.0, dual, np.array([kink, 50.0]), "average", 3)
    ax.centre_stencil(scale=0.01 * separable.STENCIL_REACH, entire=False)
    assert ax.near is not None
    centres = 0.1 + (np.arange(200) - 99.5) * 0.01
    assert np.array_equal(ax.near, np.flatnonzero(np.abs(centres - kink) < 0.025))
    assert ax.q.size < 2 * 200  # one evaluation per pixel, and the split nodes of five pixels

    def antiderivative(q: np.ndarray) -> np.ndarray:
        return np.exp(0.7 * q) / 0.7 + 0.5 * (q - kink) * np.abs(q - kink)

    edges = centres[0] - 0.005 + 0.01 * np.arange(201)
    exact = (antiderivative(edges[1:]) - antiderivative(edges[:-1])) / 0.01
    values = (np.exp(0.7 * ax.q) + np.abs(ax.q - kink))[:, None, None]
    assert np.abs(ax.pixel_average(values)[:, 0, 0] - exact).max() <= 1e-13 * np.abs(exact).max()
    wide = separable._Axis(200, 0.01, 0.1, 2.0, dual, np.array([kink]), "average", 3)
    wide.centre_stencil(scale=0.01 * separable.STENCIL_REACH * 0.99, entire=False)  # pixels too wide: split nodes
    assert wide.near is None


def test_pixels_near_a_kink_of_an_entire_integral_take_two_nodes_a_piece() -> None:
    """Between kinks a panel's 1D integrals are entire: with the stencil on, the pixels near a kink keep their
    pieces (split at the kink) but take the 2-node rule on each, one piece per pixel and two for the pixel that
    holds the kink; against the closed-form averages of exp(0.7q) plus the kink (q − k)·|q − k| (each side a
    polynomial) and against the split nodes of GT_RULES."""
    dual, _ = bases.dual("hat", kind="compact", half_width=2.0, degree=1, refine=2)
    kink = 0.10337
    axes = [separable._Axis(200, 0.01, 0.1, 2.0, dual, np.array([kink, 50.0]), "average", 3) for _ in range(2)]
    for ax, entire in zip(axes, (True, False)):
        ax.centre_stencil(scale=0.01 * separable.STENCIL_REACH, entire=entire)
    two, rules = axes
    assert two.near is not None and rules.near is not None and np.array_equal(two.near, rules.near)
    assert two.q.size == 200 + 4 + 2 * (two.near.size + 1)
    assert two.q.size < rules.q.size

    def antiderivative(q: np.ndarray) -> np.ndarray:
        return np.exp(0.7 * q) / 0.7 + (q - kink) ** 3 / 3.0 * np.sign(q - kink)

    centres = 0.1 + (np.arange(200) - 99.5) * 0.01
    edges = centres[0] - 0.005 + 0.01 * np.arange(201)
    exact = (antiderivative(edges[1:]) - antiderivative(edges[:-1])) / 0.01
    # the 2-node rule errs by (0.7·pitch)⁴/4320 ≈ 5.6e-13 of exp(0.7q) (measured 6.4e-13 of the maximum)
    for ax, bound in zip(axes, (1e-12, 1e-13)):
        values = (np.exp(0.7 * ax.q) + (ax.q - kink) * np.abs(ax.q - kink))[:, None, None]
        assert np.abs(ax.pixel_average(values)[:, 0, 0] - exact).max() <= bound * np.abs(exact).max()


@pytest.mark.parametrize("mode", ["exact", "approx"])
def test_ground_truth_of_small_pixels_matches_independent_route(mode: str) -> None:
    """10 µm pixels (the centre stencil): panels, a rectangle, an LED and a disk against the exact C model."""
    head, sensor = forward.Head(h=4.0, d=30.0, x=0.7, y=-0.4), forward.Sensor(20, 12, 0.01)
    flt = forward.Filter.dual(bases.dual("bell", kind="compact", half_width=1.0, degree=1, refine=2)[0])
    for src, bound in ((sources()[0], 1e-9), (sources()[1], 1e-9), (sources()[2], 1e-9),
                       (round_sources()[0], 1e-4), (round_sources()[2], 1e-4)):
        fast = forward.ground_truth(src, head, flt, sensor, mode=mode)  # type: ignore[arg-type]
        ref = forward.ground_truth(src, head, flt, sensor, mode=mode, order=8, image_tol=0.0)  # type: ignore[arg-type]
        assert close(fast, ref) <= bound
