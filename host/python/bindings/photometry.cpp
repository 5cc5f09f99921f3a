// SPDX-License-Identifier: MIT
// filtercam._core bindings of photometry out of a light field (host/include/filtercam/photometry.h).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "bindings.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/photometry.h"
}

namespace
{

using fc_bind::check;
using LF4 = nb::ndarray<const float, nb::ndim<4>, nb::c_contig, nb::device::cpu>;
using Points = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Out1 = nb::ndarray<nb::numpy, double, nb::ndim<1>>;
using Out2f = nb::ndarray<nb::numpy, float, nb::ndim<2>>;
using Grid = std::array<double, 8>; // x0, y0, a0, b0, dx, dy, da, db

fc_lf_view view_of(const LF4 &values, const std::optional<LF4> &variance, const Grid &g)
{
    fc_lf_view v{};
    v.values = values.data();
    v.nx = static_cast<int32_t>(values.shape(0));
    v.ny = static_cast<int32_t>(values.shape(1));
    v.nb = static_cast<int32_t>(values.shape(2));
    v.na = static_cast<int32_t>(values.shape(3));
    if (variance) {
        for (size_t k = 0; k < 4; ++k) {
            if (variance->shape(k) != values.shape(k)) {
                check(FC_ERR_INVALID_ARGUMENT, "variance shape differs from values");
            }
        }
        v.variance = variance->data();
    }
    v.x0 = g[0], v.y0 = g[1], v.a0 = g[2], v.b0 = g[3];
    v.dx = g[4], v.dy = g[5], v.da = g[6], v.db = g[7];
    char err[160] = "";
    if (fc_lf_validate(&v, err, sizeof err) != FC_OK) {
        check(FC_ERR_INVALID_ARGUMENT, err);
    }
    return v;
}

template <typename T> nb::ndarray<nb::numpy, T> owned(size_t n0, size_t n1, T **data)
{
    T *p = new T[n0 * n1 ? n0 * n1 : 1];
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<T *>(q); });
    *data = p;
    const size_t shape[2] = {n0, n1};
    return nb::ndarray<nb::numpy, T>(p, n1 == 1 ? 1 : 2, shape, owner);
}

} // namespace

void bind_photometry(nb::module_ &m)
{
    m.def(
        "lf_flux",
        [](const LF4 &values, const std::optional<LF4> &variance, const Grid &grid) {
            const fc_lf_view v = view_of(values, variance, grid);
            double *w = nullptr;
            auto weights = owned<double>(static_cast<size_t>(v.nb), static_cast<size_t>(v.na), &w);
            double flux = 0.0, var = 0.0;
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_lf_flux(&v, &flux, v.variance ? &var : nullptr, w);
            }
            check(rc, "fc_lf_flux");
            return std::make_tuple(flux, v.variance ? std::optional<double>(var) : std::nullopt, weights);
        },
        nb::arg("values"), nb::arg("variance").none(), nb::arg("grid"),
        "Flux through S (W or lm), its variance (None without variance) and the direction weights W[j, i].");

    m.def(
        "lf_illuminance",
        [](const LF4 &values, const std::optional<LF4> &variance, const Grid &grid, const Points &points,
           const std::array<double, 3> &normal, int32_t oversample, int32_t threads) {
            const fc_lf_view v = view_of(values, variance, grid);
            if (points.shape(1) != 3) {
                check(FC_ERR_INVALID_ARGUMENT, "points must have shape (n, 3)");
            }
            const size_t n = points.shape(0);
            double *e = nullptr, *ev = nullptr;
            auto out = owned<double>(n, 1, &e);
            std::optional<nb::ndarray<nb::numpy, double>> out_var;
            if (v.variance) {
                out_var = owned<double>(n, 1, &ev);
            }
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_lf_illuminance(&v, points.data(), n, normal.data(), oversample, threads, e, ev);
            }
            check(rc, "fc_lf_illuminance (points must lie below S, z < 0; oversample 1..64)");
            return std::make_tuple(out, out_var);
        },
        nb::arg("values"), nb::arg("variance").none(), nb::arg("grid"), nb::arg("points"), nb::arg("normal"),
        nb::arg("oversample"), nb::arg("threads"),
        "Illuminance (W/m² or lx) at points (n, 3) on surfaces of normal `normal`, and its variance or None.");

    m.def(
        "lf_sample_rays",
        [](const LF4 &values, const Grid &grid, uint64_t count, uint64_t seed, double origin_z, int32_t threads) {
            const fc_lf_view v = view_of(values, std::nullopt, grid);
            if (count == 0) {
                check(FC_ERR_INVALID_ARGUMENT, "the number of rays must be at least 1");
            }
            float *r = nullptr;
            auto rays = owned<float>(static_cast<size_t>(count), 7, &r);
            double total = 0.0, negative = 0.0;
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_lf_sample_rays(&v, count, seed, origin_z, threads, r, &total, &negative);
            }
            check(rc, "fc_lf_sample_rays (the light field must carry positive flux; origin_z >= 0)");
            return std::make_tuple(rays, total, negative);
        },
        nb::arg("values"), nb::arg("grid"), nb::arg("count"), nb::arg("seed"), nb::arg("origin_z"), nb::arg("threads"),
        "Rays (count, 7) = x y z kx ky kz flux importance-sampled from the light field, its flux, negative flux.");
}
