// SPDX-License-Identifier: MIT
// filtercam._core bindings of the bases and dual filters (host/include/filtercam/basis.h).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/basis.h"
}

namespace
{

using fc_bind::check;
using Array1d = nb::ndarray<nb::numpy, double, nb::ndim<1>>;

// A fresh 1-D numpy array owning a copy of v.
Array1d to_numpy(const std::vector<double> &v)
{
    double *p = new double[v.size() ? v.size() : 1];
    std::memcpy(p, v.data(), sizeof(double) * v.size());
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<double *>(q); });
    return Array1d(p, {v.size()}, owner);
}

fc_basis_kind basis_kind(const std::string &name)
{
    fc_basis_kind k;
    check(fc_basis_from_name(name.c_str(), &k), ("unknown basis '" + name + "'").c_str());
    return k;
}

nb::object eval_array(const fc_filter1d &f, nb::ndarray<const double, nb::device::cpu> x)
{
    const size_t n = x.size();
    std::vector<size_t> shape(x.ndim());
    for (size_t i = 0; i < x.ndim(); ++i) {
        shape[i] = x.shape(i);
    }
    double *out = new double[n ? n : 1];
    nb::capsule owner(out, [](void *q) noexcept { delete[] static_cast<double *>(q); });
    // walk the (possibly strided) input in C order
    std::vector<size_t> idx(x.ndim(), 0);
    const double *base = x.data();
    for (size_t k = 0; k < n; ++k) {
        int64_t off = 0;
        for (size_t d = 0; d < x.ndim(); ++d) {
            off += static_cast<int64_t>(idx[d]) * x.stride(d);
        }
        out[k] = fc_filter_eval(&f, base[off]);
        for (size_t d = x.ndim(); d-- > 0;) {
            if (++idx[d] < shape[d]) {
                break;
            }
            idx[d] = 0;
        }
    }
    return nb::cast(nb::ndarray<nb::numpy, double>(out, x.ndim(), shape.data(), owner));
}

nb::dict dual_info_dict(const fc_dual_info &info)
{
    nb::dict d;
    d["biorth_bound"] = info.biorth_bound;
    d["decay"] = info.decay;
    d["gamma"] = info.gamma;
    d["truncation"] = info.truncation;
    d["coef_origin"] = info.coef_origin;
    d["coef"] = to_numpy(std::vector<double>(info.coef, info.coef + info.ncoef));
    d["l2_norm"] = info.l2_norm;
    d["l1_norm"] = info.l1_norm;
    return d;
}

} // namespace

void bind_optics_basis(nb::module_ &m)
{
    nb::class_<fc_filter1d>(m, "Filter1D", "A piecewise polynomial on uniform knots (fc_filter1d), unit spacing")
        .def_prop_ro("x0", [](const fc_filter1d &f) { return f.x0; })
        .def_prop_ro("step", [](const fc_filter1d &f) { return f.step; })
        .def_prop_ro("npieces", [](const fc_filter1d &f) { return f.npieces; })
        .def_prop_ro("degree", [](const fc_filter1d &f) { return f.degree; })
        .def(
            "coefficients",
            [](const fc_filter1d &f) {
                std::vector<double> c;
                for (int32_t p = 0; p < f.npieces; ++p) {
                    for (int32_t k = 0; k <= f.degree; ++k) {
                        c.push_back(f.coef[p][k]);
                    }
                }
                return to_numpy(c);
            },
            "Power coefficients in the local variable u ∈ [0, 1), flattened per piece ((degree + 1) per piece)")
        .def("eval", &eval_array, nb::arg("x"), "Values at the points x (any shape; float64)")
        .def(
            "breakpoints",
            [](const fc_filter1d &f) {
                std::vector<double> b(static_cast<size_t>(f.npieces) + 1);
                size_t n = 0;
                check(fc_filter_breakpoints(&f, b.data(), b.size(), &n), "breakpoints");
                return to_numpy(b);
            },
            "The knots (ascending); the filter is one polynomial between consecutive knots")
        .def("support",
             [](const fc_filter1d &f) {
                 double lo = 0, hi = 0;
                 check(fc_filter_support(&f, &lo, &hi), "support");
                 return std::make_tuple(lo, hi);
             })
        .def("integral",
             [](const fc_filter1d &f) {
                 double v = 0;
                 check(fc_filter_integral(&f, &v), "integral");
                 return v;
             })
        .def(
            "integrate_product",
            [](const fc_filter1d &f, const fc_filter1d &g, double shift) {
                double v = 0;
                check(fc_filter_integrate_product(&f, &g, shift, &v), "integrate_product");
                return v;
            },
            nb::arg("other"), nb::arg("shift") = 0.0, "∫ self(x)·other(x − shift) dx, exact");

    m.def(
        "filter_from_pieces",
        [](double x0, double step, nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> coef) {
            fc_filter1d f;
            std::memset(&f, 0, sizeof f);
            if (coef.shape(0) < 1 || coef.shape(0) > FC_FILTER_MAX_PIECES || coef.shape(1) < 1 ||
                coef.shape(1) > FC_FILTER_MAX_DEGREE + 1) {
                check(FC_ERR_INVALID_ARGUMENT,
                      "filter_from_pieces: coefficients must have shape (npieces, degree + 1) "
                      "with 1 <= npieces <= FC_FILTER_MAX_PIECES, degree <= FC_FILTER_MAX_DEGREE");
            }
            f.x0 = x0;
            f.step = step;
            f.npieces = static_cast<int32_t>(coef.shape(0));
            f.degree = static_cast<int32_t>(coef.shape(1)) - 1;
            for (size_t p = 0; p < coef.shape(0); ++p) {
                for (size_t k = 0; k < coef.shape(1); ++k) {
                    f.coef[p][k] = coef(p, k);
                }
            }
            check(fc_filter_validate(&f), "filter_from_pieces");
            return f;
        },
        nb::arg("x0"), nb::arg("step"), nb::arg("coef"),
        "A piecewise polynomial from its pieces: coef[p][k] multiplies u^k on [x0 + p·step, x0 + (p + 1)·step)");
    m.def("basis_names", []() {
        std::vector<std::string> names;
        for (int k = 0; k < static_cast<int>(FC_BASIS_COUNT_); ++k) {
            names.emplace_back(fc_basis_name(static_cast<fc_basis_kind>(k)));
        }
        return names;
    });
    m.def(
        "basis_filter",
        [](const std::string &name) {
            fc_filter1d f;
            check(fc_basis_filter(basis_kind(name), &f), "basis_filter");
            return f;
        },
        nb::arg("name"));
    m.def(
        "bspline_filter",
        [](int32_t degree) {
            fc_filter1d f;
            check(fc_bspline_filter(degree, &f), "bspline_filter");
            return f;
        },
        nb::arg("degree"));
    m.def(
        "basis_is_interpolating",
        [](const std::string &name) {
            int v = 0;
            check(fc_basis_is_interpolating(basis_kind(name), &v), "basis_is_interpolating");
            return v != 0;
        },
        nb::arg("name"));
    m.def(
        "basis_gram",
        [](const std::string &name) {
            std::vector<double> a(32);
            size_t n = 0;
            check(fc_basis_gram(basis_kind(name), a.data(), a.size(), &n), "basis_gram");
            a.resize(n);
            return to_numpy(a);
        },
        nb::arg("name"));
    m.def(
        "dual_design",
        [](const std::string &basis, const std::string &kind, double tolerance, double half_width, int32_t degree,
           int32_t refine, const std::string &objective) {
            fc_dual_spec s;
            std::memset(&s, 0, sizeof s);
            if (kind == "exact") {
                s.kind = FC_DUAL_EXACT;
            } else if (kind == "compact") {
                s.kind = FC_DUAL_COMPACT;
            } else {
                check(FC_ERR_INVALID_ARGUMENT, ("unknown dual kind '" + kind + "'").c_str());
            }
            if (objective == "min_l2") {
                s.objective = FC_DUAL_MIN_L2;
            } else if (objective == "smooth") {
                s.objective = FC_DUAL_SMOOTH;
            } else {
                check(FC_ERR_INVALID_ARGUMENT, ("unknown dual objective '" + objective + "'").c_str());
            }
            s.tolerance = tolerance;
            s.half_width = half_width;
            s.gen_degree = degree;
            s.refine = refine;
            fc_filter1d f;
            fc_dual_info info;
            check(fc_dual_design(basis_kind(basis), &s, &f, &info), "dual_design");
            return std::make_tuple(f, dual_info_dict(info));
        },
        nb::arg("basis"), nb::arg("kind"), nb::arg("tolerance"), nb::arg("half_width"), nb::arg("degree"),
        nb::arg("refine"), nb::arg("objective"));
    m.def(
        "biorth_error",
        [](const fc_filter1d &basis, const fc_filter1d &dual) {
            double e = 0;
            check(fc_biorth_error(&basis, &dual, &e), "biorth_error");
            return e;
        },
        nb::arg("basis"), nb::arg("dual"));
    m.def(
        "gauss_legendre",
        [](int32_t n) {
            std::vector<double> x(n > 0 && n <= 64 ? static_cast<size_t>(n) : 1), w(x.size());
            check(fc_gauss_legendre(n, x.data(), w.data()), "gauss_legendre");
            return std::make_tuple(to_numpy(x), to_numpy(w));
        },
        nb::arg("n"));
}
