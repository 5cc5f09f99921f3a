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
#include "calib_common.hpp"
#include "record.hpp"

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
    const char *packing = f.packing == FC_PACKING_MIPI ? "mipi" : f.packing == FC_PACKING_FLOAT ? "float" : "none";
    return fc_bind::record({{"fourcc", f.fourcc},
                            {"name", fourcc_name(f.fourcc)},
                            {"layout", layout_name(f.layout)},
                            {"packing", packing},
                            {"bits", f.bits},
                            {"width", nb::make_tuple(f.width_min, f.width_max, f.width_step)},
                            {"height", nb::make_tuple(f.height_min, f.height_max, f.height_step)}});
}

nb::dict desc_dict(const fc_camera_desc &c)
{
    return fc_bind::record({{"uri", std::string(c.uri)},
                            {"name", std::string(c.name)},
                            {"driver", std::string(c.driver)},
                            {"bus", std::string(c.bus)},
                            {"backend", fc_camera_backend_name(c.backend)}});
}

nb::dict info_dict(const fc_camera_frame &f)
{
    const fc_camera_frame_info &i = f.info;
    return fc_bind::record({{"sequence", i.sequence},
                            {"dropped_before", i.dropped_before},
                            {"renumbered", i.renumbered != 0},
                            {"late", i.late != 0},
                            {"error", i.error != 0},
                            {"timestamp_ns", i.timestamp_ns},
                            {"timestamp_eof", i.timestamp_eof != 0},
                            {"controller_us", fc_bind::known(i.controller_time_valid, i.controller_us)},
                            {"controller_bound_us", fc_bind::known(i.controller_time_valid, i.controller_bound_us)},
                            {"exposure_us", fc_bind::known(i.exposure_known, i.exposure_us)}, // no exposure control
                            {"gain", i.gain},
                            {"gain_raw", i.gain_raw},
                            {"black_level", i.black_level},
                            {"bits", i.bits},
                            {"white_level", i.white_level},
                            {"trigger_index", fc_bind::known(i.trigger_index >= 0, i.trigger_index)},
                            {"head_mm", nb::make_tuple(i.head_mm[0], i.head_mm[1], i.head_mm[2], i.head_mm[3])},
                            {"format", fourcc_name(f.format.fourcc)},
                            {"zero_copy", f.zero_copy != 0}});
}

// The camera; outlives the Python handle while frames are still out (they hold a reference).
struct CamState {
    fc_camera *cam = nullptr;
    std::mutex mu;     // frames are released from whichever thread drops the last array
    nb::object render; // a simulated camera's render hook (CameraHandle.sim_set_render); None: the forward model
    ~CamState()
    {
        fc_camera_close(cam);
    }
};

// The sim camera's render hook in Python: render(x_mm, y_mm, exposure_us) -> (irradiance W/m² float64 of
// height × width, noise_index or None). Runs on the camera's render thread, so it takes the GIL.
fc_result render_trampoline(void *user, double x_mm, double y_mm, double exposure_us, double *irradiance, size_t n,
                            uint64_t *noise_index)
{
    auto *st = static_cast<CamState *>(user);
    nb::gil_scoped_acquire locked;
    try {
        nb::tuple r = nb::cast<nb::tuple>(st->render(x_mm, y_mm, exposure_us));
        auto a = nb::cast<nb::ndarray<const double, nb::c_contig, nb::device::cpu>>(r[0]);
        if (a.size() != n) {
            throw nb::value_error("the render hook returned an image of the wrong size");
        }
        std::memcpy(irradiance, a.data(), n * sizeof *irradiance);
        if (!r[1].is_none()) {
            *noise_index = nb::cast<uint64_t>(r[1]);
        }
        return FC_OK;
    } catch (nb::python_error &e) {
        e.discard_as_unraisable("filtercam simulated camera render hook");
    } catch (const std::exception &e) {
        PyErr_SetString(PyExc_ValueError, e.what());
        PyErr_WriteUnraisable(nullptr);
    }
    return FC_ERR_INVALID_ARGUMENT;
}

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
            nb::gil_scoped_release unlocked; // a render thread may be waiting for the GIL in the render hook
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
        nb::list modes;
        for (int m = FC_TRIGGER_FREE_RUN; m <= FC_TRIGGER_PULSE_WIDTH; m++) {
            if (r.trigger_modes & FC_TRIGGER_BIT(m)) {
                modes.append(fc_trigger_mode_name(static_cast<fc_trigger_mode>(m)));
            }
        }
        return fc_bind::record(
            {{"exposure_us", nb::make_tuple(r.exposure_min_us, r.exposure_max_us, r.exposure_step_us)},
             {"gain", nb::make_tuple(r.gain_min, r.gain_max)},
             {"trigger_modes", modes},
             {"max_buffers", r.max_buffers}});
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
        return fc_bind::record({{"format", fourcc_name(got.fourcc)},
                                {"fourcc", got.fourcc},
                                {"width", got.width},
                                {"height", got.height},
                                {"buffers", got.buffers},
                                {"trigger", fc_trigger_mode_name(got.trigger)},
                                {"exposure_us", fc_bind::known(!std::isnan(got.exposure_us), got.exposure_us)},
                                {"gain", got.gain}});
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
        return fc_bind::record({{"delivered", s.delivered},
                                {"dropped", s.dropped},
                                {"renumbered", s.renumbered},
                                {"late", s.late},
                                {"errors", s.errors},
                                {"requeued", s.requeued}});
    }

    // The simulator's noise-free irradiance of the last frame (a copy), or None for other cameras.
    void sim_set_render(nb::object fn)
    {
        fc_camera *cam = get();
        check(fc_camera_sim_set_render(cam, fn.is_none() ? nullptr : render_trampoline, state_.get()));
        state_->render = fn;
    }

    fc_calib_bind::Calibration *sim_calibration()
    {
        const fc_sensor *sensor = fc_camera_sim_sensor(get());
        if (!sensor) {
            raise_camera(FC_ERR_UNSUPPORTED, "only a simulated camera knows its sensor's calibration");
        }
        auto cal = std::make_unique<fc_calib_bind::Calibration>();
        fc_calib_bind::check(fc_sensor_calibration(sensor, 1.0, &cal->c), "the simulated sensor is not linear");
        fc_calibration_set_id(&cal->c);
        return cal.release();
    }

    double sim_electrons_per_wm2()
    {
        const fc_sensor *sensor = fc_camera_sim_sensor(get());
        if (!sensor) {
            raise_camera(FC_ERR_UNSUPPORTED, "only a simulated camera knows its sensor");
        }
        return fc_sensor_electrons_per_wm2(fc_sensor_get_model(sensor));
    }

    uintptr_t address()
    {
        return reinterpret_cast<uintptr_t>(get());
    }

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
        .def("stop",
             [](CameraHandle &h) {
                 fc_result rc;
                 {
                     nb::gil_scoped_release unlocked; // the render hook may be waiting for the GIL
                     rc = fc_camera_stop(h.get());
                 }
                 h.check(rc);
             })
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
        .def("sim_irradiance", &CameraHandle::sim_irradiance)
        .def("sim_set_render", &CameraHandle::sim_set_render, nb::arg("render").none(),
             "Simulated camera: render(x_mm, y_mm, exposure_us) -> (irradiance W/m², noise_index or None) replaces "
             "the forward model (None restores it); only while stopped.")
        .def(
            "sim_unplug_after",
            [](CameraHandle &h, uint32_t frames) { h.check(fc_camera_sim_unplug_after(h.get(), frames)); },
            nb::arg("frames"),
            "Simulated camera, fault injection: unplugged after `frames` more frames (0: now); every later dequeue "
            "fails with FC_ERR_DISCONNECTED.")
        .def("sim_calibration", &CameraHandle::sim_calibration, nb::rv_policy::take_ownership,
             "Simulated camera: the calibration that is its sensor (fc_sensor_calibration) at gain 1.")
        .def("sim_electrons_per_wm2", &CameraHandle::sim_electrons_per_wm2,
             "Simulated camera: photo-electrons per second of a unit-response pixel per W/m².")
        .def_prop_ro("address", &CameraHandle::address, "The fc_camera pointer (for the sequencer).");
}
