# SPDX-License-Identifier: MIT
"""Physical masks: splits reproduce the dual filter, transmissions stay in [0, 1], PNG/SVG exports are valid."""
from __future__ import annotations

import json
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from filtercam.errors import InputError
from filtercam.optics import masks, masks_export

SVG_NS = {"svg": "http://www.w3.org/2000/svg"}


def signed_dual(x: np.ndarray) -> np.ndarray:
    """A signed, symmetric, compactly supported test filter on [-2, 2] (shape like a dual of width 4)."""
    ax = np.abs(x)
    return np.where(ax <= 2.0, (1.0 - ax / 2.0) * (1.0 - 0.75 * x * x) * 0.9, 0.0)


def box(x: np.ndarray) -> np.ndarray:
    return np.where(np.abs(x) < 0.5, 1.0, 0.0)


def design(split: masks.Split, **kw: object) -> masks.MaskSet:
    args: dict = dict(basis="test", dual="signed", spacing_mm=10.0, pixel_mm=0.1, split=split)
    args.update(kw)
    return masks.design_masks(signed_dual, (-2.0, 2.0), **args)


@pytest.mark.parametrize("split", ["posneg", "offset"])
@pytest.mark.parametrize("common", [False, True])
def test_passes_reproduce_filter_to_16bit(split: masks.Split, common: bool) -> None:
    m = design(split, common_scale=common)
    assert len(m.passes) == 2
    assert np.max(np.abs(m.recombine() - m.filter2d)) < 1e-12 * np.abs(m.filter2d).max()
    quant = sum(p.weight for p in m.passes) * 0.5 / masks.QUANT_LEVELS
    err = np.max(np.abs(m.recombine(quantized=True) - m.filter2d))
    assert err <= quant * (1 + 1e-9)
    assert err > 0.0  # quantisation is real: 16-bit levels do not represent the filter exactly


@pytest.mark.parametrize("split", ["posneg", "offset"])
def test_transmission_within_unit_interval_and_peak_one(split: masks.Split) -> None:
    m = design(split)
    for p in m.passes:
        assert p.transmission.min() >= 0.0 and p.transmission.max() <= 1.0
        assert p.transmission.max() == pytest.approx(1.0, abs=1e-12)
        assert p.quantized().max() == masks.QUANT_LEVELS


def test_posneg_parts_are_disjoint_and_signed_correctly() -> None:
    m = design("posneg")
    pos, neg = m.passes
    assert (pos.sign, neg.sign) == (1, -1)
    assert np.all(pos.transmission * neg.transmission == 0.0)
    np.testing.assert_allclose(pos.transmission / pos.scale, np.clip(m.filter2d, 0, None), atol=1e-15)
    np.testing.assert_allclose(neg.transmission / neg.scale, np.clip(-m.filter2d, 0, None), atol=1e-15)
    common = design("posneg", common_scale=True)
    assert common.passes[0].scale == common.passes[1].scale


def test_offset_split_structure() -> None:
    m = design("offset")
    off, open_ = m.passes
    assert m.offset == pytest.approx(-m.filter2d.min())
    assert np.all(open_.transmission == 1.0) and open_.weight == m.offset and open_.sign == -1
    assert off.transmission.min() == pytest.approx(0.0, abs=1e-12)


def test_unscale_recovers_filtered_reading() -> None:
    """Physical readings of a random radiance field through each film, un-scaled, equal the signed filter's."""
    rng = np.random.default_rng(7)
    for split in masks.SPLITS:
        m = design(split)
        field = rng.uniform(0.0, 1.0, m.filter2d.shape)
        area = m.pixel_mm**2
        readings = {p.name: float((p.transmission * field).sum() * area) for p in m.passes}
        expected = float((m.filter2d * field).sum() * area) / m.spacing_mm**2
        assert m.unscale(readings) == pytest.approx(expected, rel=1e-12)
    with pytest.raises(InputError):
        m.unscale({"offset": 1.0})


def test_pixel_averages_preserve_the_integral() -> None:
    integral_1d = 0.9  # 1.8 * ∫_0^2 (1 - x/2)(1 - 0.75 x²) dx = 1.8 * 0.5
    # pitch not commensurate with the support: with the knots given, the pixel averages are exact
    m = design("posneg", pixel_mm=0.37, breakpoints=[-2.0, 0.0, 2.0])
    film_integral = m.filter2d.sum() * (m.pixel_mm / m.spacing_mm) ** 2
    assert film_integral == pytest.approx(integral_1d**2, rel=1e-13)
    # each pixel's average equals the analytic integral over the pixel (cubic pieces: exact)
    a = masks.pixel_averages(signed_dual, 9, 0.5, breakpoints=[-2.0, 0.0, 2.0])
    def signed_int(x: np.ndarray) -> np.ndarray:  # ∫_0^x of signed_dual
        u = np.minimum(np.abs(x), 2.0)
        return np.sign(x) * 0.9 * (u - u * u / 4 - 0.25 * u**3 + 0.09375 * u**4)

    edges = (np.arange(10) - 4.5) * 0.5
    np.testing.assert_allclose(a, (signed_int(edges[1:]) - signed_int(edges[:-1])) / 0.5, rtol=1e-13, atol=1e-15)
    # without knots the error is small but not zero
    m2 = design("posneg", pixel_mm=0.37)
    assert abs(m2.filter2d.sum() * (m2.pixel_mm / m2.spacing_mm) ** 2 - 0.81) < 1e-5


def test_efficiency_and_snr_of_a_nonnegative_filter() -> None:
    m = masks.design_masks(box, (-0.5, 0.5), basis="box", dual="box", spacing_mm=10.0, pixel_mm=0.05,
                           split="posneg")
    assert len(m.passes) == 1 and m.passes[0].efficiency == pytest.approx(1.0)
    assert m.snr_relative == pytest.approx(1.0) and m.snr_vs_box == pytest.approx(1.0)
    signed = design("posneg")
    offset = design("offset")
    assert 0.0 < signed.snr_relative < 1.0 and 0.0 < offset.snr_relative < 1.0
    # closed form: |∫F| / sqrt(A Σ w_p² ∫T_p) on the pixel grid
    w = [p.weight for p in offset.passes]
    var = sum(wp**2 * p.transmission.sum() for wp, p in zip(w, offset.passes, strict=True))
    assert offset.snr_relative == pytest.approx(offset.filter2d.sum() / np.sqrt(offset.filter2d.size * var))


@pytest.mark.integration  # a whole command or a long sweep
def test_png_round_trip(tmp_path: Path) -> None:
    pixel = masks.pixel_pitch_mm(dpi=2400)
    m = design("posneg", pixel_mm=pixel)
    path = masks_export.write_png(m.passes[1], m.pixel_mm, tmp_path / "neg.png")
    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and raw[12:16] == b"IHDR"
    width, height, depth, colour = struct.unpack(">IIBB", raw[16:26])
    assert (width, height, depth, colour) == (m.pixels, m.pixels, 16, 0)
    with Image.open(path) as img:
        assert img.mode == "I;16" and img.size == (m.pixels, m.pixels)
        assert img.info["dpi"][0] == pytest.approx(2400, abs=0.01)
        np.testing.assert_array_equal(np.array(img), m.passes[1].quantized())
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize("mode", ["image", "rects"])
def test_svg_parses_with_fiducials_and_labels(tmp_path: Path, mode: masks_export.SvgMode) -> None:
    m = design("offset")
    text = masks_export.svg_text(m, m.passes[0], mode=mode, max_cells=32)
    root = ET.fromstring(text)
    assert root.tag == "{http://www.w3.org/2000/svg}svg" and root.get("width", "").endswith("mm")
    ids = {el.get("id") for el in root.iter()}
    assert set(masks_export.FIDUCIAL_IDS) <= ids
    assert {"scale-bar", "mask", "step-wedge"} <= ids
    labels = {el.get("id"): "".join(el.itertext()) for el in root.iter("{http://www.w3.org/2000/svg}text")
              if el.get("class") == "label"}
    assert "basis: test" in labels["label-basis"] and "dual: signed" in labels["label-basis"]
    assert "pass: offset" in labels["label-pass"]
    assert f"kappa = {m.passes[0].scale:.9g}" in labels["label-scale"]
    assert f"{m.size_mm:.3f} x {m.size_mm:.3f} mm" in labels["label-size"]
    # fiducials sit symmetrically about the mask centre, outside the mask
    fids = [root.find(f".//svg:g[@id='{f}']", SVG_NS) for f in masks_export.FIDUCIAL_IDS]
    xs = sorted({float(f.get("data-x-mm")) for f in fids})
    assert len(xs) == 2 and xs[1] - xs[0] == pytest.approx(m.size_mm + 2 * masks_export.FIDUCIAL_OFFSET_MM)
    if mode == "rects":
        rects = root.findall(".//svg:g[@id='mask']/svg:rect", SVG_NS)
        assert len(rects) == 32 * 32
        width = sum(float(r.get("width")) for r in rects[:32])
        assert width == pytest.approx(m.size_mm)


def test_export_all_writes_manifest_and_files(tmp_path: Path) -> None:
    m = design("posneg", pixel_mm=0.2)
    manifest_path = masks_export.export_all(m, tmp_path / "out")
    data = json.loads(manifest_path.read_text())
    assert [p["name"] for p in data["passes"]] == ["positive", "negative"]
    for p, mp in zip(data["passes"], m.passes, strict=True):
        assert p["scale"] == mp.scale and p["weight"] == mp.weight and p["sign"] == mp.sign
        assert (tmp_path / "out" / p["files"]["png"]).is_file()
        ET.parse(tmp_path / "out" / p["files"]["svg"])
    assert not list((tmp_path / "out").glob("*.tmp"))


@pytest.mark.parametrize(
    "kwargs",
    [dict(pixel_mm=30.0), dict(spacing_mm=0.0), dict(spacing_mm=float("nan")), dict(split="diagonal")],
)
def test_bad_design_input(kwargs: dict) -> None:
    with pytest.raises(InputError):
        design(**{"split": "posneg", **kwargs})


def test_bad_resolution_and_filter() -> None:
    for kw in (dict(dpi=0.0), dict(pixel_um=-1.0), dict(), dict(dpi=600.0, pixel_um=10.0)):
        with pytest.raises(InputError):
            masks.pixel_pitch_mm(**kw)
    with pytest.raises(InputError):
        masks.design_masks(lambda x: x * np.nan, (-1, 1), basis="b", dual="d", spacing_mm=1, pixel_mm=0.01,
                           split="posneg")
    with pytest.raises(InputError):
        masks.design_masks(lambda x: 0 * x, (-1, 1), basis="b", dual="d", spacing_mm=1, pixel_mm=0.01,
                           split="posneg")


@pytest.mark.parametrize("basis,kind,support", [("bell", "compact", 4.0), ("hat", "compact", 3.5),
                                                ("bspline3", "compact", 6.0), ("bell", "exact", None)])
@pytest.mark.integration  # a whole command or a long sweep
def test_masks_of_the_real_duals(basis: str, kind: str, support: float | None) -> None:
    from filtercam.optics.dual_filters import resolve_dual

    df = resolve_dual(basis, kind, support, tolerance=1e-8)
    assert df.biorth_error < 1e-7
    m = masks.design_masks(df.phi, df.support, basis=basis, dual=df.label, spacing_mm=10.0,
                           pixel_mm=masks.pixel_pitch_mm(dpi=600), split="posneg", breakpoints=df.breakpoints)
    # the film's integral is the filter's (∫Φ′ = 1 for these partition-of-unity bases), pixel averages being exact
    assert m.profile.sum() * m.pixel_mm / m.spacing_mm == pytest.approx(1.0, abs=1e-7)
    assert np.max(np.abs(m.recombine(quantized=True) - m.filter2d)) <= sum(p.weight for p in m.passes) / 65535
    assert min(p.transmission.min() for p in m.passes) >= 0.0
    assert max(p.transmission.max() for p in m.passes) == pytest.approx(1.0)
    assert len(m.passes) == 2  # every dual but the box's is signed


def test_film_pixelation_costs_second_order_biorthogonality() -> None:
    from filtercam.optics.dual_filters import resolve_dual

    df = resolve_dual("bell", "compact", 4.0)
    errs = []
    for dpi in (300.0, 600.0, 1200.0):
        m = masks.design_masks(df.phi, df.support, basis="bell", dual="c", spacing_mm=10.0, split="posneg",
                               pixel_mm=masks.pixel_pitch_mm(dpi=dpi), breakpoints=df.breakpoints, snap=True)
        errs.append(masks.film_biorth_error(m.profile, m.pixel_mm / m.spacing_mm, df.basis_phi, df.basis_support,
                                            df.basis_breakpoints))
    assert errs[0] < 1e-4
    assert 3.0 < errs[0] / errs[1] < 5.0 and 3.0 < errs[1] / errs[2] < 5.0  # O((Δ/h)²)
    # a discontinuous dual (box) suffers to first order unless its edges fall on pixel edges
    box = resolve_dual("box", "exact", None)
    for snap, bound in ((False, 1e-2), (True, 1e-14)):
        m = masks.design_masks(box.phi, box.support, basis="box", dual="exact", spacing_mm=10.0, split="posneg",
                               pixel_mm=masks.pixel_pitch_mm(dpi=600), breakpoints=box.breakpoints, snap=snap)
        err = masks.film_biorth_error(m.profile, m.pixel_mm / m.spacing_mm, box.basis_phi, box.basis_support,
                                      box.basis_breakpoints)
        assert err < bound and (snap or err > 1e-4)
