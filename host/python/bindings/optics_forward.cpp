// SPDX-License-Identifier: MIT
// filtercam._core bindings of the forward model and the light sources (filtercam/forward.h, filtercam/source.h).
//
// A source crosses the boundary as a flat list of leaves (kind, parameters, data array or None, interpolation)
// with one weight per leaf; filtercam.optics.forward builds that list from its composable source classes.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bindings.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/forward.h"
#include "filtercam/separable.h"
}

namespace
{

using fc_bind::check;
using Data = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Leaf = std::tuple<std::string, std::vector<double>, std::optional<Data>, int>;
using Geometry = std::tuple<double, double, double, double, int32_t, int32_t, double, double, int32_t, int32_t>;
using Options = std::tuple<int32_t, std::string, int32_t, double, int32_t, int32_t, double>;
using Nodes = nb::ndarray<const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Factor = nb::ndarray<double, nb::ndim<3>, nb::c_contig, nb::device::cpu>; // written in place

// The C sources of a leaf list and their weighted sum; the leaves' arrays stay referenced by `leaves`.
struct SourceSet {
    std::vector<fc_source> parts;
    std::vector<const fc_source *> ptrs;
    std::vector<double> weights;
    fc_source sum;
};

void need(const std::vector<double> &p, size_t n, const std::string &kind)
{
    if (p.size() != n) {
        check(FC_ERR_INVALID_ARGUMENT, (kind + ": wrong number of parameters").c_str());
    }
}

fc_pose pose_of(const std::vector<double> &p)
{
    fc_pose pose;
    for (int k = 0; k < 3; ++k) {
        pose.centre[k] = p[k], pose.normal[k] = p[3 + k];
    }
    pose.rotation = p[6];
    return pose;
}

fc_source make_leaf(const Leaf &leaf)
{
    const auto &[kind, p, data, interp] = leaf;
    fc_source s;
    fc_result r = FC_ERR_INVALID_ARGUMENT;
    const fc_interp ip = interp ? FC_INTERP_LINEAR : FC_INTERP_NEAREST;
    if (kind == "point") {
        need(p, 4, kind);
        r = fc_source_point(&s, p.data(), p[3]);
    } else if (kind == "disk") {
        need(p, 9, kind);
        const fc_pose pose = pose_of(p);
        r = fc_source_disk(&s, &pose, p[7], p[8]);
    } else if (kind == "rect") {
        need(p, 10, kind);
        const fc_pose pose = pose_of(p);
        r = fc_source_rect(&s, &pose, p[7], p[8], p[9]);
    } else if (kind == "led") {
        need(p, 10, kind);
        const fc_pose pose = pose_of(p);
        r = fc_source_led(&s, &pose, p[7], p[8], p[9]);
    } else if (kind == "panel") {
        need(p, 10, kind);
        if (!data || data->ndim() != 2) {
            check(FC_ERR_INVALID_ARGUMENT, "panel: the texture must be a 2-D array");
        }
        const fc_pose pose = pose_of(p);
        r = fc_source_panel(&s, &pose, p[7], p[8], data->data(), static_cast<int32_t>(data->shape(1)),
                            static_cast<int32_t>(data->shape(0)), ip, p[9]);
    } else if (kind == "lightfield") {
        need(p, 8, kind);
        if (!data || data->ndim() != 4) {
            check(FC_ERR_INVALID_ARGUMENT, "light field: the samples must be a 4-D array");
        }
        const int32_t n[4] = {static_cast<int32_t>(data->shape(0)), static_cast<int32_t>(data->shape(1)),
                              static_cast<int32_t>(data->shape(3)), static_cast<int32_t>(data->shape(2))};
        r = fc_source_lightfield(&s, data->data(), n, p.data(), p.data() + 4, ip);
    } else {
        check(FC_ERR_INVALID_ARGUMENT, ("unknown source kind '" + kind + "'").c_str());
    }
    check(r, ("source '" + kind + "'").c_str());
    return s;
}

void build(const std::vector<Leaf> &leaves, const std::vector<double> &weights, SourceSet *set)
{
    if (leaves.empty() || leaves.size() != weights.size()) {
        check(FC_ERR_INVALID_ARGUMENT, "source: one weight per leaf, at least one leaf");
    }
    set->parts.reserve(leaves.size()); // no reallocation: ptrs point into parts
    for (const Leaf &l : leaves) {
        set->parts.push_back(make_leaf(l));
    }
    for (const fc_source &s : set->parts) {
        set->ptrs.push_back(&s);
    }
    set->weights = weights;
    check(fc_source_sum(&set->sum, set->ptrs.data(), set->weights.data(), set->ptrs.size()), "source sum");
}

fc_scan_geometry geometry_of(const Geometry &t)
{
    fc_scan_geometry g;
    std::memset(&g, 0, sizeof g);
    std::tie(g.h, g.d, g.x0, g.y0, g.nx, g.ny, g.pitch_x, g.pitch_y, g.width, g.height) = t;
    check(fc_geometry_validate(&g), "geometry");
    return g;
}

fc_head_filter filter_of(const fc_filter1d *fx, const fc_filter1d *fy, const std::string &scaling, double kappa)
{
    fc_head_filter f = {fx, fy, FC_FILTER_DUAL, kappa};
    if (scaling == "dual") {
        f.scaling = FC_FILTER_DUAL;
    } else if (scaling == "transmission") {
        f.scaling = FC_FILTER_TRANSMISSION;
    } else if (scaling == "pinhole") {
        f.scaling = FC_FILTER_PINHOLE;
    } else {
        check(FC_ERR_INVALID_ARGUMENT, ("unknown filter scaling '" + scaling + "'").c_str());
    }
    if (f.scaling != FC_FILTER_PINHOLE && !fx) {
        check(FC_ERR_NULL_ARGUMENT, "filter: a profile is required");
    }
    return f;
}

fc_forward_options options_of(const Options &t)
{
    fc_forward_options o;
    check(fc_forward_options_default(&o), "options");
    std::string pixel;
    std::tie(o.order, pixel, o.sub_order, o.tol, o.max_depth, o.threads, o.image_tol) = t;
    if (pixel == "centre") {
        o.pixel = FC_PIXEL_CENTRE;
    } else if (pixel == "average") {
        o.pixel = FC_PIXEL_AVERAGE;
    } else {
        check(FC_ERR_INVALID_ARGUMENT, ("unknown pixel mode '" + pixel + "'").c_str());
    }
    return o;
}

// A new C-contiguous float64 array of `shape` owning `n` values.
nb::object new_array(std::vector<size_t> shape, double **data)
{
    size_t n = 1;
    for (size_t s : shape) {
        n *= s;
    }
    double *p = new double[n ? n : 1];
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<double *>(q); });
    *data = p;
    return nb::cast(nb::ndarray<nb::numpy, double>(p, shape.size(), shape.data(), owner));
}

// One factor of the separable disk model (filtercam/separable.h): (npix, nt, nk).
nb::object sep_factor(bool chord, const fc_filter1d *profile, double centre, double h, Vector q, Vector qw, Nodes pix,
                      size_t npix, double kappa, double d, Vector t, Vector a, Vector b, int32_t threads)
{
    if (qw.shape(0) != q.shape(0) || pix.shape(0) != q.shape(0) || b.shape(0) != a.shape(0)) {
        check(FC_ERR_INVALID_ARGUMENT, "separable factor: q, qw, pix (and the two emitter arrays) differ in length");
    }
    const fc_sep_axis axis = {profile, centre, h, q.data(), qw.data(), pix.data(), q.shape(0), npix};
    const fc_sep_terms terms = {kappa, d, t.data(), t.shape(0), threads};
    const size_t nk = a.shape(0), len = npix * terms.nt * nk;
    double *out = nullptr;
    nb::object arr = new_array({npix, terms.nt, nk}, &out);
    fc_result r;
    {
        nb::gil_scoped_release release;
        r = chord ? fc_sep_chord_factor(&axis, &terms, a.data(), b.data(), nk, out, len)
                  : fc_sep_point_factor(&axis, &terms, a.data(), b.data(), nk, out, len);
    }
    check(r, chord ? "separable chord factor" : "separable point factor");
    return arr;
}

} // namespace

void bind_optics_forward(nb::module_ &m)
{
    m.def(
        "filter_open",
        [](double half_width) {
            fc_filter1d f;
            check(fc_filter_open(half_width, &f), "open aperture");
            return f;
        },
        nb::arg("half_width"), "An open-aperture profile: 1 on [−half_width, half_width) (unit spacing)");
    m.def(
        "forward_images",
        [](const std::vector<Leaf> &leaves, const std::vector<double> &weights, const Geometry &geom,
           std::optional<std::tuple<int32_t, int32_t>> head, const fc_filter1d *fx, const fc_filter1d *fy,
           const std::string &scaling, double kappa, const Options &opts, const std::string &what) {
            SourceSet set;
            build(leaves, weights, &set);
            const fc_scan_geometry g = geometry_of(geom);
            const fc_head_filter f = filter_of(fx, fy, scaling, kappa);
            const fc_forward_options o = options_of(opts);
            int gt = -1;
            if (what == "gt_exact") {
                gt = FC_GT_EXACT;
            } else if (what == "gt_approx") {
                gt = FC_GT_APPROX;
            } else if (what != "irradiance") {
                check(FC_ERR_INVALID_ARGUMENT, ("unknown quantity '" + what + "'").c_str());
            }
            const size_t img = static_cast<size_t>(g.width) * g.height;
            double *out = nullptr;
            nb::object arr = head ? new_array({size_t(g.height), size_t(g.width)}, &out)
                                  : new_array({size_t(g.nx), size_t(g.ny), size_t(g.height), size_t(g.width)}, &out);
            const size_t len = head ? img : img * g.nx * g.ny;
            fc_result r;
            {
                nb::gil_scoped_release release;
                if (head) {
                    const auto [hm, hn] = *head;
                    r = gt < 0 ? fc_forward_image(&set.sum, &g, hm, hn, &f, &o, out, len)
                               : fc_ground_truth_image(&set.sum, &g, hm, hn, &f, (fc_gt_mode)gt, &o, out, len);
                } else {
                    r = gt < 0 ? fc_forward_scan(&set.sum, &g, &f, &o, out, len)
                               : fc_ground_truth_scan(&set.sum, &g, &f, (fc_gt_mode)gt, &o, out, len);
                }
            }
            check(r, gt < 0 ? "forward model" : "ground truth");
            return arr;
        },
        nb::arg("leaves"), nb::arg("weights"), nb::arg("geometry"), nb::arg("head").none(), nb::arg("fx").none(),
        nb::arg("fy").none(), nb::arg("scaling"), nb::arg("kappa"), nb::arg("options"), nb::arg("what"),
        "Sensor images (or ground-truth coefficients) of one head (height, width) or of every head "
        "(nx, ny, height, width); see filtercam.optics.forward");
    m.def(
        "forward_at",
        [](const std::vector<Leaf> &leaves, const std::vector<double> &weights, const Geometry &geom, int32_t hm,
           int32_t hn, const fc_filter1d *fx, const fc_filter1d *fy, const std::string &scaling, double kappa,
           const Options &opts, double s, double t) {
            SourceSet set;
            build(leaves, weights, &set);
            const fc_scan_geometry g = geometry_of(geom);
            const fc_head_filter f = filter_of(fx, fy, scaling, kappa);
            const fc_forward_options o = options_of(opts);
            double e = 0.0;
            check(fc_forward_irradiance_at(&set.sum, &g, hm, hn, &f, &o, s, t, &e), "forward model");
            return e;
        },
        nb::arg("leaves"), nb::arg("weights"), nb::arg("geometry"), nb::arg("m"), nb::arg("n"), nb::arg("fx").none(),
        nb::arg("fy").none(), nb::arg("scaling"), nb::arg("kappa"), nb::arg("options"), nb::arg("s"), nb::arg("t"),
        "E_mn at one sensor point (s, t)");
    m.def(
        "source_radiance",
        [](const std::vector<Leaf> &leaves, const std::vector<double> &weights, Data rays) {
            if (rays.ndim() != 2 || rays.shape(1) != 4) {
                check(FC_ERR_INVALID_ARGUMENT, "rays must have shape (n, 4)");
            }
            SourceSet set;
            build(leaves, weights, &set);
            const size_t n = rays.shape(0);
            double *out = nullptr;
            nb::object arr = new_array({n}, &out);
            const double *r = rays.data();
            fc_result rc = FC_OK;
            {
                nb::gil_scoped_release release;
                for (size_t i = 0; i < n && rc == FC_OK; ++i) {
                    rc = fc_source_radiance(&set.sum, r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3], &out[i]);
                }
            }
            check(rc, "radiance");
            return arr;
        },
        nb::arg("leaves"), nb::arg("weights"), nb::arg("rays"), "Radiance of rays (x, y, a, b), shape (n, 4) → (n,)");
    m.def(
        "source_flux",
        [](const std::vector<Leaf> &leaves, const std::vector<double> &weights) {
            SourceSet set;
            build(leaves, weights, &set);
            fc_source_flux_info f;
            check(fc_source_flux(&set.sum, &f), "flux");
            return std::make_tuple(f.total_w, f.through_s_w);
        },
        nb::arg("leaves"), nb::arg("weights"), "(total flux, flux through S) in W");
    m.def(
        "sep_jump_correction",
        [](const fc_filter1d *profile, double centre, double h, Vector q, Vector qw, Nodes pix, double kappa, double d,
           Vector t, double cx, double radius, Vector edges, size_t nk, Vector w, Vector jumps, Factor factor,
           int32_t threads) {
            if (qw.shape(0) != q.shape(0) || pix.shape(0) != q.shape(0) || edges.shape(0) < 2 ||
                w.shape(0) != (edges.shape(0) - 1) * nk) {
                check(FC_ERR_INVALID_ARGUMENT, "separable jump correction: q, qw, pix differ in length, or the "
                                               "weights are not (panels × nodes)");
            }
            const fc_sep_axis axis = {profile, centre, h, q.data(), qw.data(), pix.data(), q.shape(0), factor.shape(0)};
            const fc_sep_terms terms = {kappa, d, t.data(), t.shape(0), threads};
            const fc_sep_disk disk = {cx, radius,   edges.data(), edges.shape(0) - 1,
                                      nk, w.data(), jumps.data(), jumps.shape(0)};
            fc_result r;
            {
                nb::gil_scoped_release release;
                r = fc_sep_jump_correction(&axis, &terms, &disk, factor.data(), factor.size());
            }
            check(r, "separable jump correction");
        },
        nb::arg("profile"), nb::arg("centre"), nb::arg("h"), nb::arg("q"), nb::arg("qw"), nb::arg("pix"),
        nb::arg("kappa"), nb::arg("d"), nb::arg("t"), nb::arg("cx"), nb::arg("radius"), nb::arg("edges"), nb::arg("nk"),
        nb::arg("w"), nb::arg("jumps"), nb::arg("factor").noconvert(), nb::arg("threads"),
        "Adds the jump correction to the point factor[pix, r, k] in place (filtercam/separable.h)");
    for (const bool chord : {false, true}) {
        m.def(
            chord ? "sep_chord_factor" : "sep_point_factor",
            [chord](const fc_filter1d *profile, double centre, double h, Vector q, Vector qw, Nodes pix, size_t npix,
                    double kappa, double d, Vector t, Vector a, Vector b, int32_t threads) {
                return sep_factor(chord, profile, centre, h, q, qw, pix, npix, kappa, d, t, a, b, threads);
            },
            nb::arg("profile"), nb::arg("centre"), nb::arg("h"), nb::arg("q"), nb::arg("qw"), nb::arg("pix"),
            nb::arg("npix"), nb::arg("kappa"), nb::arg("d"), nb::arg("t"), nb::arg(chord ? "lo" : "p"),
            nb::arg(chord ? "hi" : "w"), nb::arg("threads"),
            chord ? "The chord factor C[pix, r, k] of the separable disk model (filtercam/separable.h)"
                  : "The point factor A[pix, r, k] of the separable disk model (filtercam/separable.h)");
    }
}
