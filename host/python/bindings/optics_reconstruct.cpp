// SPDX-License-Identifier: MIT
// filtercam._core bindings of the light-field reconstruction (host/include/filtercam/reconstruct.h).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <cstring>
#include <optional>
#include <string>

#include "bindings.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/reconstruct.h"
}

namespace {

using fc_bind::check;
using Input4 = nb::ndarray<const float, nb::ndim<4>, nb::device::cpu>;
using Output4 = nb::ndarray<nb::numpy, float, nb::ndim<4>>;
using Given4 = nb::ndarray<float, nb::ndim<4>, nb::device::cpu>;

fc_view4f view_of(const Input4 &a) {
    fc_view4f v;
    v.data = a.data();
    for (int k = 0; k < 4; ++k) {
        v.shape[k] = static_cast<int64_t>(a.shape(k));
        v.stride[k] = a.stride(k);
    }
    return v;
}

// A new C-contiguous float32 array of the given shape, and its writable view.
Output4 new_output(const int64_t shape[4], fc_view4f_mut *view) {
    const size_t n = static_cast<size_t>(shape[0] * shape[1] * shape[2] * shape[3]);
    float *p = new float[n ? n : 1];
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<float *>(q); });
    view->data = p;
    std::memcpy(view->shape, shape, sizeof view->shape);
    view->stride[3] = 1;
    view->stride[2] = shape[3];
    view->stride[1] = shape[2] * shape[3];
    view->stride[0] = shape[1] * shape[2] * shape[3];
    const size_t s[4] = {static_cast<size_t>(shape[0]), static_cast<size_t>(shape[1]), static_cast<size_t>(shape[2]),
                         static_cast<size_t>(shape[3])};
    return Output4(p, 4, s, owner);
}

template <typename T> T parse(const std::string &name, const char *const *names, int count, const char *what) {
    for (int i = 0; i < count; ++i)
        if (name == names[i]) return static_cast<T>(i);
    check(FC_ERR_INVALID_ARGUMENT, (std::string("unknown ") + what + " '" + name + "'").c_str());
    return static_cast<T>(0);
}

fc_basis_kind basis_kind(const std::string &name) {
    fc_basis_kind k;
    check(fc_basis_from_name(name.c_str(), &k), ("unknown basis '" + name + "'").c_str());
    return k;
}

// A caller-provided output array (any strides) as a writable view; its shape must be `shape`.
void view_given(Given4 &a, const int64_t shape[4], fc_view4f_mut *view, const char *what) {
    view->data = a.data();
    for (int k = 0; k < 4; ++k) {
        view->shape[k] = static_cast<int64_t>(a.shape(k));
        view->stride[k] = a.stride(k);
        if (view->shape[k] != shape[k] || (view->stride[k] == 0 && shape[k] > 1))
            check(FC_ERR_INVALID_ARGUMENT, what);
    }
}

}  // namespace

void bind_optics_reconstruct(nb::module_ &m) {
    m.def(
        "reconstruct",
        [](Input4 e, std::optional<Input4> e_var, double h, double d, double x0, double y0, double pitch_x,
           double pitch_y, const std::string &mode, const std::string &basis, const std::string &sensor_basis,
           int32_t threads, const std::string &edge, double out_x0, double out_y0, double out_step_x,
           double out_step_y, int32_t out_nx, int32_t out_ny, std::optional<Given4> out_given,
           std::optional<Given4> out_var_given) {
            static const char *const modes[] = {"exact", "approx"};
            static const char *const edges[] = {"nan", "zero"};
            fc_scan_geometry g;
            std::memset(&g, 0, sizeof g);
            g.h = h;
            g.d = d;
            g.x0 = x0;
            g.y0 = y0;
            g.nx = static_cast<int32_t>(e.shape(0));
            g.ny = static_cast<int32_t>(e.shape(1));
            g.height = static_cast<int32_t>(e.shape(2));
            g.width = static_cast<int32_t>(e.shape(3));
            g.pitch_x = pitch_x;
            g.pitch_y = pitch_y;
            fc_recon_params p;
            check(fc_recon_default_params(&g, &p), "reconstruct: geometry");
            p.mode = parse<fc_recon_mode>(mode, modes, 2, "mode");
            p.basis = basis_kind(basis);
            p.sensor_basis = basis_kind(sensor_basis);
            p.edge = parse<fc_recon_edge>(edge, edges, 2, "edge policy");
            p.threads = threads;
            p.out_x0 = out_x0;
            p.out_y0 = out_y0;
            p.out_step_x = out_step_x;
            p.out_step_y = out_step_y;
            p.out_nx = out_nx;
            p.out_ny = out_ny;
            fc_lightfield_meta meta;
            check(fc_recon_meta(&g, &p, &meta), "reconstruct: parameters");
            const int64_t shape[4] = {out_nx, out_ny, g.height, g.width};
            fc_view4f ev = view_of(e), vv;
            fc_view4f_mut ov, ovv;
            std::optional<Output4> out, out_var;  // new arrays, unless the caller passed its own
            if (out_given) view_given(*out_given, shape, &ov, "reconstruct: `out` has the wrong shape or strides");
            else out = new_output(shape, &ov);
            if (out_var_given && !e_var) check(FC_ERR_INVALID_ARGUMENT, "reconstruct: `out_variance` needs `variance`");
            if (e_var) {
                vv = view_of(*e_var);
                if (out_var_given)
                    view_given(*out_var_given, shape, &ovv, "reconstruct: `out_variance` has the wrong shape or strides");
                else out_var = new_output(shape, &ovv);
            }
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_reconstruct(&g, &p, &ev, e_var ? &vv : nullptr, &ov, e_var ? &ovv : nullptr);
            }
            check(rc, "reconstruct");
            nb::object values = out ? nb::cast(*out) : nb::cast(*out_given);
            nb::object variance = nb::none();
            if (e_var) variance = out_var ? nb::cast(*out_var) : nb::cast(*out_var_given);
            return std::make_tuple(values, variance);
        },
        nb::arg("e"), nb::arg("e_var").none(), nb::arg("h"), nb::arg("d"), nb::arg("x0"), nb::arg("y0"),
        nb::arg("pitch_x"), nb::arg("pitch_y"), nb::arg("mode"), nb::arg("basis"), nb::arg("sensor_basis"),
        nb::arg("threads"), nb::arg("edge"), nb::arg("out_x0"), nb::arg("out_y0"), nb::arg("out_step_x"),
        nb::arg("out_step_y"), nb::arg("out_nx"), nb::arg("out_ny"), nb::arg("out").none() = nb::none(),
        nb::arg("out_var").none() = nb::none(),
        "Reconstruct the light field (values, variance or None); see filtercam.optics.reconstruct");
}
