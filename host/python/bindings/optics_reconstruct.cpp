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
#include <vector>

#include "bindings.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/reconstruct.h"
#include "filtercam/reconstruct_stream.h"
}

namespace
{

using fc_bind::check;
using Input4 = nb::ndarray<const float, nb::ndim<4>, nb::device::cpu>;
using Given4 = nb::ndarray<float, nb::ndim<4>, nb::device::cpu>;

// The C view (fc_view3f, fc_view4f and their _mut forms) of an array of as many dimensions as the view has.
template <typename V, typename A> V view_of(A &a)
{
    constexpr int n = sizeof V::shape / sizeof V::shape[0];
    V v;
    v.data = a.data();
    for (int k = 0; k < n; ++k) {
        v.shape[k] = static_cast<int64_t>(a.shape(k));
        v.stride[k] = a.stride(k);
    }
    return v;
}

template <typename T> T parse(const std::string &name, const char *const *names, int count, const char *what)
{
    for (int i = 0; i < count; ++i) {
        if (name == names[i]) {
            return static_cast<T>(i);
        }
    }
    check(FC_ERR_INVALID_ARGUMENT, (std::string("unknown ") + what + " '" + name + "'").c_str());
    return static_cast<T>(0);
}

fc_basis_kind basis_kind(const std::string &name)
{
    fc_basis_kind k;
    check(fc_basis_from_name(name.c_str(), &k), ("unknown basis '" + name + "'").c_str());
    return k;
}

// A caller-provided output array (any strides) as a writable view; its shape must be `shape`.
void view_given(Given4 &a, const int64_t shape[4], fc_view4f_mut *view, const char *what)
{
    view->data = a.data();
    for (int k = 0; k < 4; ++k) {
        view->shape[k] = static_cast<int64_t>(a.shape(k));
        view->stride[k] = a.stride(k);
        if (view->shape[k] != shape[k] || (view->stride[k] == 0 && shape[k] > 1)) {
            check(FC_ERR_INVALID_ARGUMENT, what);
        }
    }
}

// Geometry and parameters of a reconstruction from the Python call's arguments.
void setup_of(int32_t nx, int32_t ny, int32_t height, int32_t width, double h, double d, double x0, double y0,
              double pitch_x, double pitch_y, const std::string &mode, const std::string &basis,
              const std::string &sensor_basis, int32_t threads, const std::string &edge, double out_x0, double out_y0,
              double out_step_x, double out_step_y, int32_t out_nx, int32_t out_ny, fc_scan_geometry *gp,
              fc_recon_params *pp)
{
    static const char *const modes[] = {"exact", "approx"};
    static const char *const edges[] = {"nan", "zero"};
    fc_scan_geometry &g = *gp;
    std::memset(&g, 0, sizeof g);
    g.h = h;
    g.d = d;
    g.x0 = x0;
    g.y0 = y0;
    g.nx = nx;
    g.ny = ny;
    g.height = height;
    g.width = width;
    g.pitch_x = pitch_x;
    g.pitch_y = pitch_y;
    fc_recon_params &p = *pp;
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
}

using Input3 = nb::ndarray<const float, nb::ndim<3>, nb::device::cpu>;
using Given3 = nb::ndarray<float, nb::ndim<3>, nb::device::cpu>;

// The streaming reconstruction (reconstruct_stream.h): one C stream, closed with the object. Rows pushed borrowed
// are kept referenced here until the C stream no longer reads them (ring more pushes).
class ReconStream
{
  public:
    ReconStream(const fc_scan_geometry &g, const fc_recon_params &p, bool with_variance, int32_t row_begin,
                int32_t row_end, std::optional<std::tuple<int32_t, int32_t>> columns)
    {
        char err[200] = "";
        const int v = with_variance ? 1 : 0;
        if (columns) {
            check(fc_recon_stream_open_tile(&g, &p, v, row_begin, row_end, std::get<0>(*columns), std::get<1>(*columns),
                                            &s_, err, sizeof err),
                  err);
        } else if (row_begin == 0 && row_end == p.out_nx) {
            check(fc_recon_stream_open(&g, &p, v, &s_, err, sizeof err), err);
        } else {
            check(fc_recon_stream_open_rows(&g, &p, v, row_begin, row_end, &s_, err, sizeof err), err);
        }
        kept_.resize(static_cast<size_t>(fc_recon_stream_ring(s_)));
    }
    ~ReconStream()
    {
        fc_recon_stream_close(s_);
    }
    ReconStream(const ReconStream &) = delete;
    ReconStream &operator=(const ReconStream &) = delete;

    void push(Input3 e, std::optional<Input3> var)
    {
        fc_view3f ev = view_of<fc_view3f>(e), vv;
        if (var) {
            vv = view_of<fc_view3f>(*var);
        }
        fc_result r;
        {
            nb::gil_scoped_release release;
            r = fc_recon_stream_push(s_, &ev, var ? &vv : nullptr);
        }
        check(r, fc_recon_stream_error(s_));
    }

    // Without a copy: the arrays must already be float32 (no conversion, which would hand in a temporary).
    void push_borrowed(nb::object e, nb::object var)
    {
        Input3 ea = nb::cast<Input3>(e, false);
        fc_view3f ev = view_of<fc_view3f>(ea), vv;
        const bool has_var = !var.is_none();
        if (has_var) {
            Input3 va = nb::cast<Input3>(var, false);
            vv = view_of<fc_view3f>(va);
        }
        fc_result r;
        {
            nb::gil_scoped_release release;
            r = fc_recon_stream_push_borrowed(s_, &ev, has_var ? &vv : nullptr);
        }
        check(r, fc_recon_stream_error(s_));
        kept_[pushed_++ % kept_.size()] = nb::make_tuple(e, var); // releases the row pushed ring rows ago
    }

    int32_t pop(Given3 out, std::optional<Given3> out_var)
    {
        fc_view3f_mut ov = view_of<fc_view3f_mut>(out), ovv;
        if (out_var) {
            ovv = view_of<fc_view3f_mut>(*out_var);
        }
        int32_t row = -1;
        fc_result r;
        {
            nb::gil_scoped_release release;
            r = fc_recon_stream_pop(s_, &ov, out_var ? &ovv : nullptr, &row);
        }
        check(r, fc_recon_stream_error(s_));
        return row;
    }

    int32_t ring() const
    {
        return fc_recon_stream_ring(s_);
    }

    std::tuple<int32_t, int32_t> heads() const
    {
        int32_t first = 0, end = 0;
        check(fc_recon_stream_heads(s_, &first, &end), "reconstruction stream");
        return {first, end};
    }

    void set_batch(int32_t rows)
    {
        check(fc_recon_stream_set_batch(s_, rows), fc_recon_stream_error(s_));
        kept_.resize(static_cast<size_t>(fc_recon_stream_ring(s_)));
    }

    std::tuple<int32_t, int32_t> pop_block(Given4 out, std::optional<Given4> out_var)
    {
        fc_view4f_mut ov = view_of<fc_view4f_mut>(out), ovv;
        if (out_var) {
            ovv = view_of<fc_view4f_mut>(*out_var);
        }
        int32_t first = 0, count = 0;
        fc_result r;
        {
            nb::gil_scoped_release release;
            r = fc_recon_stream_pop_block(s_, &ov, out_var ? &ovv : nullptr, &first, &count);
        }
        check(r, fc_recon_stream_error(s_));
        return {first, count};
    }

    std::tuple<int32_t, int32_t> head_columns() const
    {
        int32_t first = 0, end = 0;
        check(fc_recon_stream_head_columns(s_, &first, &end), "reconstruction stream");
        return {first, end};
    }

  private:
    fc_recon_stream *s_ = nullptr;
    std::vector<nb::object> kept_; // per ring slot: the borrowed (images, variance) the C stream may still read
    size_t pushed_ = 0;
};

} // namespace

void bind_optics_reconstruct(nb::module_ &m)
{
    m.def(
        "reconstruct",
        [](Input4 e, std::optional<Input4> e_var, double h, double d, double x0, double y0, double pitch_x,
           double pitch_y, const std::string &mode, const std::string &basis, const std::string &sensor_basis,
           int32_t threads, const std::string &edge, double out_x0, double out_y0, double out_step_x, double out_step_y,
           int32_t out_nx, int32_t out_ny, Given4 out, std::optional<Given4> out_var) {
            fc_scan_geometry g;
            fc_recon_params p;
            setup_of(static_cast<int32_t>(e.shape(0)), static_cast<int32_t>(e.shape(1)),
                     static_cast<int32_t>(e.shape(2)), static_cast<int32_t>(e.shape(3)), h, d, x0, y0, pitch_x, pitch_y,
                     mode, basis, sensor_basis, threads, edge, out_x0, out_y0, out_step_x, out_step_y, out_nx, out_ny,
                     &g, &p);
            fc_lightfield_meta meta;
            check(fc_recon_meta(&g, &p, &meta), "reconstruct: parameters");
            const int64_t shape[4] = {out_nx, out_ny, g.height, g.width};
            fc_view4f ev = view_of<fc_view4f>(e), vv;
            fc_view4f_mut ov, ovv;
            view_given(out, shape, &ov, "reconstruct: `out` has the wrong shape or strides");
            if (e_var.has_value() != out_var.has_value()) {
                check(FC_ERR_INVALID_ARGUMENT, "reconstruct: `out_variance` is given exactly when `variance` is");
            }
            if (e_var) {
                vv = view_of<fc_view4f>(*e_var);
                view_given(*out_var, shape, &ovv, "reconstruct: `out_variance` has the wrong shape or strides");
            }
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_reconstruct(&g, &p, &ev, e_var ? &vv : nullptr, &ov, e_var ? &ovv : nullptr);
            }
            check(rc, "reconstruct");
            nb::object values = nb::cast(out);
            nb::object variance = out_var ? nb::cast(*out_var) : nb::none();
            return std::make_tuple(values, variance);
        },
        nb::arg("e"), nb::arg("e_var").none(), nb::arg("h"), nb::arg("d"), nb::arg("x0"), nb::arg("y0"),
        nb::arg("pitch_x"), nb::arg("pitch_y"), nb::arg("mode"), nb::arg("basis"), nb::arg("sensor_basis"),
        nb::arg("threads"), nb::arg("edge"), nb::arg("out_x0"), nb::arg("out_y0"), nb::arg("out_step_x"),
        nb::arg("out_step_y"), nb::arg("out_nx"), nb::arg("out_ny"), nb::arg("out"), nb::arg("out_var").none(),
        "Reconstruct the light field into out (and out_var with e_var): (values, variance or None); see "
        "filtercam.optics.reconstruct (which allocates both with filtercam.optics.aligned)");
    nb::class_<ReconStream>(m, "ReconStream", "Streaming reconstruction; see filtercam.optics.reconstruct.stream")
        .def(
            "__init__",
            [](ReconStream *self, int32_t nx, int32_t ny, int32_t height, int32_t width, double h, double d, double x0,
               double y0, double pitch_x, double pitch_y, const std::string &mode, const std::string &basis,
               const std::string &sensor_basis, int32_t threads, const std::string &edge, double out_x0, double out_y0,
               double out_step_x, double out_step_y, int32_t out_nx, int32_t out_ny, bool with_variance,
               std::optional<int32_t> row_begin, std::optional<int32_t> row_end,
               std::optional<std::tuple<int32_t, int32_t>> columns) {
                fc_scan_geometry g;
                fc_recon_params p;
                setup_of(nx, ny, height, width, h, d, x0, y0, pitch_x, pitch_y, mode, basis, sensor_basis, threads,
                         edge, out_x0, out_y0, out_step_x, out_step_y, out_nx, out_ny, &g, &p);
                new (self) ReconStream(g, p, with_variance, row_begin.value_or(0), row_end.value_or(out_nx), columns);
            },
            nb::arg("nx"), nb::arg("ny"), nb::arg("height"), nb::arg("width"), nb::arg("h"), nb::arg("d"),
            nb::arg("x0"), nb::arg("y0"), nb::arg("pitch_x"), nb::arg("pitch_y"), nb::arg("mode"), nb::arg("basis"),
            nb::arg("sensor_basis"), nb::arg("threads"), nb::arg("edge"), nb::arg("out_x0"), nb::arg("out_y0"),
            nb::arg("out_step_x"), nb::arg("out_step_y"), nb::arg("out_nx"), nb::arg("out_ny"),
            nb::arg("with_variance"), nb::arg("row_begin").none() = nb::none(), nb::arg("row_end").none() = nb::none(),
            nb::arg("columns").none() = nb::none())
        .def("push", &ReconStream::push, nb::arg("e"), nb::arg("var").none() = nb::none(),
             "Hand in the next head row (ny, rows, cols) and its variance")
        .def("push_borrowed", &ReconStream::push_borrowed, nb::arg("e"), nb::arg("var").none() = nb::none(),
             "The same without a copy: the stream reads the float32 arrays in place (kept referenced) until ring "
             "more rows have been pushed; do not modify them meanwhile")
        .def("pop", &ReconStream::pop, nb::arg("out"), nb::arg("out_var").none() = nb::none(),
             "Write the next finished output row into out (out_ny, rows, cols); its index, or -1 if none is ready")
        .def("set_batch", &ReconStream::set_batch, nb::arg("rows"),
             "Compute this many output rows together in pop_block (before the first push)")
        .def("pop_block", &ReconStream::pop_block, nb::arg("out"), nb::arg("out_var").none() = nb::none(),
             "Write the next block of output rows into out (batch, out_ny, rows, cols) once all are ready: (first, "
             "count), count = 0 if not ready")
        .def_prop_ro("ring", &ReconStream::ring, "head rows held at most")
        .def_prop_ro("heads", &ReconStream::heads, "the head rows [first, end) the stream takes")
        .def_prop_ro("head_columns", &ReconStream::head_columns,
                     "the head columns [first, end) every pushed row holds");
}
