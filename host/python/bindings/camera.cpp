// SPDX-License-Identifier: MIT
// filtercam._core bindings of the camera API: one handle per camera, frames as zero-copy numpy arrays whose owner
// gives the buffer back to the driver when the last array referring to it is gone.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <Python.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "bindings.hpp"

extern "C" {
#include "filtercam/camera.h"
#include "filtercam/camera_sim.h"
}

namespace
{

// The exception class is chosen in Python (filtercam.camera_errors) by the result's name, never its number.
const char *result_name(fc_result rc)
{
    switch (rc) {
    case FC_ERR_INVALID_ARGUMENT:
        return "invalid_argument";
    case FC_ERR_NO_DEVICE:
        return "no_device";
    case FC_ERR_ACCESS:
        return "access";
    case FC_ERR_BUSY:
        return "busy";
    case FC_ERR_DISCONNECTED:
        return "disconnected";
    case FC_ERR_TIMEOUT:
        return "timeout";
    case FC_ERR_INTERRUPTED:
        return "interrupted";
    case FC_ERR_STATE:
        return "state";
    case FC_ERR_UNSUPPORTED:
        return "unsupported";
    case FC_ERR_NO_MEMORY:
        return "no_memory";
    default:
        return "other";
    }
}

[[noreturn]] void raise_camera(fc_result rc, const std::string &message)
{
    nb::module_::import_("filtercam.camera_errors")
        .attr("raise_camera_error")(result_name(rc), message.empty() ? fc_result_message(rc) : message);
    throw nb::python_error();
}

std::string fourcc_name(uint32_t fourcc)
{
    char s[5] = {static_cast<char>(fourcc & 0xff), static_cast<char>((fourcc >> 8) & 0xff),
                 static_cast<char>((fourcc >> 16) & 0xff), static_cast<char>((fourcc >> 24) & 0xff), 0};
    std::string name(s);
    while (!name.empty() && name.back() == ' ') {
        name.pop_back();
    }
    return name;
}

const char *layout_name(fc_pixel_layout l)
{
    switch (l) {
    case FC_LAYOUT_MONO:
        return "mono";
    case FC_LAYOUT_BAYER_RGGB:
        return "RGGB";
    case FC_LAYOUT_BAYER_BGGR:
        return "BGGR";
    case FC_LAYOUT_BAYER_GRBG:
        return "GRBG";
    case FC_LAYOUT_BAYER_GBRG:
        return "GBRG";
    }
    return "unknown";
}

nb::dict format_dict(const fc_camera_format &f)
{
    nb::dict d;
    d["fourcc"] = f.fourcc;
    d["name"] = fourcc_name(f.fourcc);
    d["layout"] = layout_name(f.layout);
    d["packing"] = f.packing == FC_PACKING_MIPI ? "mipi" : f.packing == FC_PACKING_FLOAT ? "float" : "none";
    d["bits"] = f.bits;
    d["width"] = nb::make_tuple(f.width_min, f.width_max, f.width_step);
    d["height"] = nb::make_tuple(f.height_min, f.height_max, f.height_step);
    return d;
}

nb::dict desc_dict(const fc_camera_desc &c)
{
    nb::dict d;
    d["uri"] = std::string(c.uri);
    d["name"] = std::string(c.name);
    d["driver"] = std::string(c.driver);
    d["bus"] = std::string(c.bus);
    d["backend"] = fc_camera_backend_name(c.backend);
    return d;
}

nb::dict info_dict(const fc_camera_frame &f)
{
    const fc_camera_frame_info &i = f.info;
    nb::dict d;
    d["sequence"] = i.sequence;
    d["dropped_before"] = i.dropped_before;
    d["renumbered"] = i.renumbered != 0;
    d["late"] = i.late != 0;
    d["error"] = i.error != 0;
    d["timestamp_ns"] = i.timestamp_ns;
    d["timestamp_eof"] = i.timestamp_eof != 0;
    d["controller_us"] = i.controller_time_valid ? nb::object(nb::int_(i.controller_us)) : nb::none();
    d["controller_bound_us"] = i.controller_time_valid ? nb::object(nb::float_(i.controller_bound_us)) : nb::none();
    d["exposure_us"] = i.exposure_known ? nb::object(nb::float_(i.exposure_us)) : nb::none(); // no exposure control
    d["gain"] = i.gain;
    d["gain_raw"] = i.gain_raw;
    d["black_level"] = i.black_level;
    d["bits"] = i.bits;
    d["white_level"] = i.white_level;
    d["trigger_index"] = i.trigger_index >= 0 ? nb::object(nb::int_(i.trigger_index)) : nb::none();
    d["head_mm"] = nb::make_tuple(i.head_mm[0], i.head_mm[1], i.head_mm[2], i.head_mm[3]);
    d["format"] = fourcc_name(f.format.fourcc);
    d["zero_copy"] = f.zero_copy != 0;
    return d;
}

// The camera; outlives the Python handle while frames are still out (they hold a reference).
struct CamState {
    fc_camera *cam = nullptr;
    std::mutex mu; // frames are released from whichever thread drops the last array
    ~CamState()
    {
        fc_camera_close(cam);
    }
};

// One dequeued frame: the owner of its arrays. Destroying it gives the buffer back.
struct FrameRef {
    std::shared_ptr<CamState> state;
    fc_camera_frame frame;
    ~FrameRef()
    {
        if (!state) {
            return; // never filled
        }
        std::lock_guard<std::mutex> lock(state->mu);
        fc_camera_release(state->cam, &frame);
    }
};

class CameraHandle
{
  public:
    explicit CameraHandle(const std::string &uri)
    {
        char err[FC_CAMERA_ERR_MAX] = "";
        fc_camera *cam = nullptr;
        fc_result rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_camera_open(uri.c_str(), &cam, err, sizeof err);
        }
        if (rc != FC_OK) {
            raise_camera(rc, err);
        }
        state_ = std::make_shared<CamState>();
        state_->cam = cam;
    }

    fc_camera *get()
    {
        if (!state_) {
            throw nb::value_error("the camera is closed");
        }
        return state_->cam;
    }

    void check(fc_result rc)
    {
        if (rc != FC_OK) {
            raise_camera(rc, fc_camera_last_error(get()));
        }
    }

    // Stop streaming and drop the handle's reference; the camera closes once every frame is gone too.
    void close()
    {
        if (!state_) {
            return;
        }
        {
            std::lock_guard<std::mutex> lock(state_->mu);
            fc_camera_stop(state_->cam);
        }
        state_.reset();
    }

    nb::dict describe()
    {
        fc_camera_desc d;
        check(fc_camera_describe(get(), &d));
        return desc_dict(d);
    }

    nb::list formats()
    {
        fc_camera_format f[128];
        size_t n = 0;
        check(fc_camera_formats(get(), f, 128, &n));
        nb::list l;
        for (size_t i = 0; i < n && i < 128; i++) {
            l.append(format_dict(f[i]));
        }
        return l;
    }

    nb::dict ranges()
    {
        fc_camera_ranges r;
        check(fc_camera_ranges_get(get(), &r));
        nb::dict d;
        d["exposure_us"] = nb::make_tuple(r.exposure_min_us, r.exposure_max_us, r.exposure_step_us);
        d["gain"] = nb::make_tuple(r.gain_min, r.gain_max);
        nb::list modes;
        for (int m = FC_TRIGGER_FREE_RUN; m <= FC_TRIGGER_PULSE_WIDTH; m++) {
            if (r.trigger_modes & FC_TRIGGER_BIT(m)) {
                modes.append(fc_trigger_mode_name(static_cast<fc_trigger_mode>(m)));
            }
        }
        d["trigger_modes"] = modes;
        d["max_buffers"] = r.max_buffers;
        return d;
    }

    nb::dict configure(uint32_t fourcc, uint32_t width, uint32_t height, uint32_t buffers, const std::string &trigger,
                       double exposure_us, double gain, uint32_t late_us)
    {
        fc_camera_config cfg, got;
        fc_camera_config_init(&cfg);
        cfg.fourcc = fourcc;
        cfg.width = width;
        cfg.height = height;
        cfg.buffers = buffers;
        if (fc_trigger_mode_parse(trigger.c_str(), &cfg.trigger) != FC_OK) {
            raise_camera(FC_ERR_INVALID_ARGUMENT,
                         "unknown trigger mode '" + trigger + "': use free-run, external or pulse-width");
        }
        cfg.exposure_us = exposure_us;
        cfg.gain = gain;
        cfg.late_us = late_us;
        fc_camera *cam = get();
        fc_result rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_camera_configure(cam, &cfg, &got);
        }
        check(rc);
        nb::dict d;
        d["format"] = fourcc_name(got.fourcc);
        d["fourcc"] = got.fourcc;
        d["width"] = got.width;
        d["height"] = got.height;
        d["buffers"] = got.buffers;
        d["trigger"] = fc_trigger_mode_name(got.trigger);
        d["exposure_us"] = std::isnan(got.exposure_us) ? nb::none() : nb::object(nb::float_(got.exposure_us));
        d["gain"] = got.gain;
        return d;
    }

    // Wait for a frame in slices, so that Ctrl-C is seen; returns (array, info) or None on timeout.
    std::optional<nb::tuple> dequeue(int timeout_ms)
    {
        fc_camera *cam = get();
        auto ref = std::make_unique<FrameRef>();
        ref->state = state_;
        int left = timeout_ms;
        for (;;) {
            const int slice = left < 0 || left > 100 ? 100 : left;
            fc_result rc;
            {
                nb::gil_scoped_release unlocked;
                rc = fc_camera_dequeue(cam, slice, &ref->frame);
            }
            if (rc == FC_OK) {
                break;
            }
            if (rc != FC_ERR_TIMEOUT) {
                ref->state.reset(); // nothing to release
                check(rc);
            }
            if (PyErr_CheckSignals() != 0) {
                ref->state.reset();
                throw nb::python_error();
            }
            if (left >= 0) {
                left -= slice;
                if (left <= 0) {
                    ref->state.reset();
                    return std::nullopt;
                }
            }
        }
        const fc_camera_frame &f = ref->frame;
        nb::dict info = info_dict(f);
        FrameRef *raw = ref.release();
        nb::capsule owner(raw, [](void *p) noexcept { delete static_cast<FrameRef *>(p); });
        size_t shape[2] = {f.height, f.width};
        void *data = const_cast<void *>(f.data);
        nb::object array;
        if (f.sample == FC_SAMPLE_U8) {
            int64_t strides[2] = {static_cast<int64_t>(f.stride), 1};
            array = nb::cast(nb::ndarray<nb::numpy, const uint8_t, nb::ndim<2>>(data, 2, shape, owner, strides));
        } else if (f.sample == FC_SAMPLE_U16) {
            int64_t strides[2] = {static_cast<int64_t>(f.stride / 2), 1};
            array = nb::cast(nb::ndarray<nb::numpy, const uint16_t, nb::ndim<2>>(data, 2, shape, owner, strides));
        } else {
            int64_t strides[2] = {static_cast<int64_t>(f.stride / 4), 1};
            array = nb::cast(nb::ndarray<nb::numpy, const float, nb::ndim<2>>(data, 2, shape, owner, strides));
        }
        return nb::make_tuple(array, info);
    }

    nb::dict stats()
    {
        fc_camera_stats s;
        check(fc_camera_stats_get(get(), &s));
        nb::dict d;
        d["delivered"] = s.delivered;
        d["dropped"] = s.dropped;
        d["renumbered"] = s.renumbered;
        d["late"] = s.late;
        d["errors"] = s.errors;
        d["requeued"] = s.requeued;
        return d;
    }

    // The simulator's noise-free irradiance of the last frame (a copy), or None for other cameras.
    nb::object sim_irradiance()
    {
        const double *irr = fc_camera_sim_last_irradiance(get());
        const fc_sensor *s = fc_camera_sim_sensor(get());
        if (!irr || !s) {
            return nb::none();
        }
        const fc_sensor_model *m = fc_sensor_get_model(s);
        const size_t n = static_cast<size_t>(m->width) * static_cast<size_t>(m->height);
        double *copy = new double[n];
        std::memcpy(copy, irr, n * sizeof *copy);
        nb::capsule owner(copy, [](void *p) noexcept { delete[] static_cast<double *>(p); });
        size_t shape[2] = {static_cast<size_t>(m->height), static_cast<size_t>(m->width)};
        return nb::cast(nb::ndarray<nb::numpy, double, nb::ndim<2>>(copy, 2, shape, owner));
    }

  private:
    std::shared_ptr<CamState> state_;
};

} // namespace

void bind_camera(nb::module_ &m)
{
    m.def(
        "camera_list",
        [] {
            fc_camera_desc d[64];
            size_t n = 0;
            char err[256] = "";
            fc_result rc;
            {
                nb::gil_scoped_release unlocked;
                rc = fc_camera_list(d, 64, &n, err, sizeof err);
            }
            if (rc != FC_OK) {
                raise_camera(rc, err);
            }
            nb::list l;
            for (size_t i = 0; i < n && i < 64; i++) {
                l.append(desc_dict(d[i]));
            }
            return nb::make_tuple(l, std::string(err));
        },
        "Every camera of every backend (dicts) and a note on backends that could not enumerate.");

    nb::class_<CameraHandle>(m, "CameraHandle", "One open camera (use filtercam.Camera).")
        .def(nb::init<const std::string &>(), nb::arg("uri"))
        .def("close", &CameraHandle::close, "Stop streaming; the camera closes once its frames are gone too.")
        .def("describe", &CameraHandle::describe)
        .def("formats", &CameraHandle::formats)
        .def("ranges", &CameraHandle::ranges)
        .def("configure", &CameraHandle::configure, nb::arg("fourcc"), nb::arg("width"), nb::arg("height"),
             nb::arg("buffers"), nb::arg("trigger"), nb::arg("exposure_us"), nb::arg("gain"), nb::arg("late_us"))
        .def("set_exposure", [](CameraHandle &h, double us) { h.check(fc_camera_set_exposure(h.get(), us)); })
        .def("set_gain", [](CameraHandle &h, double g) { h.check(fc_camera_set_gain(h.get(), g)); })
        .def("set_trigger",
             [](CameraHandle &h, const std::string &mode) {
                 fc_trigger_mode t;
                 if (fc_trigger_mode_parse(mode.c_str(), &t) != FC_OK) {
                     raise_camera(FC_ERR_INVALID_ARGUMENT, "unknown trigger mode '" + mode + "'");
                 }
                 h.check(fc_camera_set_trigger(h.get(), t));
             })
        .def("start", [](CameraHandle &h) { h.check(fc_camera_start(h.get())); })
        .def("stop", [](CameraHandle &h) { h.check(fc_camera_stop(h.get())); })
        .def("dequeue", &CameraHandle::dequeue, nb::arg("timeout_ms"),
             "Wait for a frame (GIL released): (read-only array viewing the driver's buffer, info dict), or None.")
        .def("interrupt", [](CameraHandle &h) { fc_camera_interrupt(h.get()); })
        .def("stats", &CameraHandle::stats)
        .def(
            "attach_controller",
            [](CameraHandle &h, uintptr_t gantry) {
                h.check(fc_camera_attach_controller(h.get(), reinterpret_cast<struct fc_gantry *>(gantry)));
            },
            nb::arg("gantry_address"), "Map frame times to a controller's clock (a GantryHandle.address; 0 detaches).")
        .def("sim_irradiance", &CameraHandle::sim_irradiance);
}
