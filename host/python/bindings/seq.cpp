// SPDX-License-Identifier: MIT
// filtercam._core bindings of the sequencer core (filtercam/sequencer.h): run() releases the GIL for the whole scan;
// the writer and the film change are Python callables that the C threads call with the GIL taken; progress and
// warnings are polled (filtercam.scan.sequencer drives it).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bindings.hpp"
#include "calib_common.hpp"
#include "record.hpp"
#include "result.hpp"

extern "C" {
#include "filtercam/sequencer.h"
}

namespace
{

using PositionTuple = std::tuple<int32_t, int32_t, uint32_t, double, double>; // m, n, pass, x_mm, y_mm
using LineSpec = std::tuple<std::string, std::string, bool>;                  // chip, line name, active low

// A numpy copy of an h × w image the core owns only for the duration of a callback.
template <typename T> nb::ndarray<nb::numpy, T, nb::ndim<2>> image_copy(const T *src, uint32_t w, uint32_t h)
{
    const size_t n = static_cast<size_t>(w) * h;
    T *copy = new T[n];
    std::memcpy(copy, src, n * sizeof *copy);
    nb::capsule owner(copy, [](void *p) noexcept { delete[] static_cast<T *>(p); });
    size_t shape[2] = {h, w};
    return nb::ndarray<nb::numpy, T, nb::ndim<2>>(copy, 2, shape, owner);
}

nb::dict result_dict(const fc_seq_result &r, bool raw)
{
    nb::dict d;
    d["index"] = r.index;
    d["m"] = r.position->m;
    d["n"] = r.position->n;
    d["pass"] = r.position->pass;
    d["irradiance"] = image_copy(r.irradiance, r.width, r.height);
    d["variance"] = image_copy(r.variance, r.width, r.height);
    nb::list exposures, triggers, host_triggers, sequence, frames;
    for (uint32_t k = 0; k < r.frames; k++) {
        exposures.append(r.exposure_us[k]);
        triggers.append(r.trigger_device_us[k]);
        host_triggers.append(r.trigger_host_ns[k]);
        sequence.append(r.sequence[k]);
        if (raw) {
            frames.append(image_copy(r.raw[k], r.width, r.height));
        }
    }
    d["exposures_us"] = exposures;
    d["trigger_device_us"] = triggers;
    d["trigger_host_ns"] = host_triggers;
    d["sequence"] = sequence;
    d["raw"] = raw ? nb::object(frames) : nb::none();
    d["head_mm"] = nb::make_tuple(r.head_mm[0], r.head_mm[1]);
    d["move_id"] = r.move_id;
    d["attempts"] = r.attempts;
    nb::dict hdr;
    hdr["pixels"] = r.hdr.pixels;
    hdr["defective"] = r.hdr.defective;
    hdr["saturated"] = r.hdr.saturated;
    hdr["underexposed"] = r.hdr.underexposed;
    d["hdr"] = hdr;
    return d;
}

// The host's trigger (and optional strobe) line opened as fc_gpio; raises the error naming the role, chip and line.
fc_gpio *open_trigger_lines(const LineSpec &trigger, const std::optional<LineSpec> &strobe)
{
    fc_gpio_config gc{};
    gc.lines[FC_GPIO_TRIGGER] = {std::get<0>(trigger).c_str(), std::get<1>(trigger).c_str(), std::get<2>(trigger)};
    if (strobe) {
        gc.lines[FC_GPIO_STROBE] = {std::get<0>(*strobe).c_str(), std::get<1>(*strobe).c_str(), std::get<2>(*strobe)};
    }
    char err[FC_SEQ_MSG_MAX] = "";
    fc_gpio *g = nullptr;
    const fc_result rc = fc_gpio_open(&gc, &g, err, sizeof err);
    if (rc != FC_OK) {
        nb::dict info;
        info["message"] = std::string(err);
        fc_bind::raise_result(rc, info);
    }
    return g;
}

class SequencerHandle
{
  public:
    SequencerHandle(uintptr_t gantry, uintptr_t camera, nb::object calibration, const std::vector<PositionTuple> &pos,
                    const std::vector<double> &exposures_us, nb::object write, nb::object change_pass,
                    nb::object measured, bool raw, int32_t slide_output, const std::string &trigger,
                    uint32_t readout_us, uint32_t retries, uint32_t queue_depth, int32_t frame_timeout_ms,
                    double match_tolerance_us, const std::optional<LineSpec> &gpio_trigger,
                    const std::optional<LineSpec> &gpio_strobe)
        : calibration_(calibration), write_(write), change_pass_(change_pass), measured_(measured), raw_(raw)
    {
        fc_seq_config c;
        fc_seq_config_init(&c);
        c.gantry = reinterpret_cast<fc_gantry *>(gantry);
        c.camera = reinterpret_cast<fc_camera *>(camera);
        c.calibration = &nb::cast<fc_calib_bind::Calibration &>(calibration).c;
        std::vector<fc_seq_position> p;
        for (const auto &[m, n, pass, x, y] : pos) {
            p.push_back(fc_seq_position{m, n, pass, {x, y}});
        }
        c.positions = p.data();
        c.position_count = p.size();
        c.exposures_us = exposures_us.data();
        c.exposure_count = static_cast<uint32_t>(exposures_us.size());
        c.write = write_trampoline;
        c.write_user = this;
        if (!change_pass.is_none()) {
            c.change_pass = pass_trampoline;
            c.pass_user = this;
        }
        if (!measured.is_none()) {
            c.measured = measured_trampoline;
            c.measured_user = this;
        }
        c.slide_output = slide_output;
        if (fc_trigger_mode_parse(trigger.c_str(), &c.trigger) != FC_OK) {
            throw nb::value_error("trigger must be 'pulse-width' or 'external'");
        }
        c.readout_us = readout_us;
        c.retries = retries;
        c.queue_depth = queue_depth;
        c.frame_timeout_ms = frame_timeout_ms;
        c.match_tolerance_us = match_tolerance_us;
        char err[FC_SEQ_MSG_MAX] = "";
        if (gpio_trigger) { // the host fires the brackets on its GPIO trigger line
            c.gpio = gpio_ = open_trigger_lines(*gpio_trigger, gpio_strobe);
        }
        const fc_result rc = fc_seq_create(&c, &seq_, err, sizeof err);
        if (rc != FC_OK) {
            fc_gpio_close(gpio_);
            nb::dict info;
            info["message"] = std::string(err);
            fc_bind::raise_result(rc, info);
        }
    }

    ~SequencerHandle()
    {
        fc_seq_destroy(seq_);
        fc_gpio_close(gpio_);
    }
    SequencerHandle(const SequencerHandle &) = delete;
    SequencerHandle &operator=(const SequencerHandle &) = delete;

    // True: every position written; False: aborted (consistent). A callback's exception is re-raised as it was.
    bool run()
    {
        fc_result rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_seq_run(seq_);
        }
        if (callback_error_) {
            nb::python_error e = std::move(*callback_error_);
            callback_error_.reset();
            e.restore();
            throw nb::python_error();
        }
        if (rc == FC_ERR_INTERRUPTED) {
            return false;
        }
        if (rc != FC_OK) {
            nb::dict info;
            info["message"] = std::string(fc_seq_last_error(seq_));
            fc_bind::raise_result(rc, info);
        }
        return true;
    }

    void pause()
    {
        fc_seq_pause(seq_);
    }
    void resume()
    {
        fc_seq_resume(seq_);
    }
    void abort()
    {
        fc_seq_abort(seq_);
    }

    nb::dict progress()
    {
        fc_seq_progress p;
        fc_seq_get_progress(seq_, &p);
        static const char *const names[] = {"idle", "running", "paused", "draining", "done"};
        return fc_bind::record({{"state", names[p.state]},
                                {"measured", p.measured},
                                {"written", p.written},
                                {"total", p.total},
                                {"retries", p.retries},
                                {"warnings", p.warnings},
                                {"merge_s", p.merge_s},
                                {"write_s", p.write_s}});
    }

    std::vector<std::string> warnings()
    {
        std::vector<std::string> out;
        char buf[FC_SEQ_MSG_MAX];
        while (fc_seq_next_warning(seq_, buf, sizeof buf)) {
            out.emplace_back(buf);
        }
        return out;
    }

  private:
    // A callback's Python exception: kept (the first only) and re-raised by run(); the C core gets a failure.
    fc_result keep(nb::python_error &e, char *err, size_t errlen)
    {
        snprintf(err, errlen, "%s", e.what());
        if (!callback_error_) {
            callback_error_.emplace(std::move(e));
        }
        return FC_ERR_IO;
    }

    static fc_result write_trampoline(void *user, const fc_seq_result *r, char *err, size_t errlen)
    {
        auto *self = static_cast<SequencerHandle *>(user);
        nb::gil_scoped_acquire locked;
        try {
            self->write_(result_dict(*r, self->raw_));
            return FC_OK;
        } catch (nb::python_error &e) {
            return self->keep(e, err, errlen);
        }
    }

    static fc_result pass_trampoline(void *user, uint32_t pass, char *err, size_t errlen)
    {
        auto *self = static_cast<SequencerHandle *>(user);
        nb::gil_scoped_acquire locked;
        try {
            self->change_pass_(pass);
            return FC_OK;
        } catch (nb::python_error &e) {
            return self->keep(e, err, errlen);
        }
    }

    // An exception here cannot fail the C call: it is kept, and the run aborted (run() re-raises it).
    static void measured_trampoline(void *user, size_t index, size_t written)
    {
        auto *self = static_cast<SequencerHandle *>(user);
        nb::gil_scoped_acquire locked;
        try {
            self->measured_(index, written);
        } catch (nb::python_error &e) {
            char err[FC_SEQ_MSG_MAX];
            self->keep(e, err, sizeof err);
            fc_seq_abort(self->seq_);
        }
    }

    fc_sequencer *seq_ = nullptr;
    fc_gpio *gpio_ = nullptr;
    nb::object calibration_, write_, change_pass_, measured_;
    bool raw_;
    std::optional<nb::python_error> callback_error_;
};

} // namespace

void bind_sequencer(nb::module_ &m)
{
    nb::class_<SequencerHandle>(m, "SequencerHandle",
                                "The C sequencer core over an open gantry and camera (use filtercam.scan.sequencer).")
        .def(nb::init<uintptr_t, uintptr_t, nb::object, const std::vector<PositionTuple> &, const std::vector<double> &,
                      nb::object, nb::object, nb::object, bool, int32_t, const std::string &, uint32_t, uint32_t,
                      uint32_t, int32_t, double, const std::optional<LineSpec> &, const std::optional<LineSpec> &>(),
             nb::arg("gantry_address"), nb::arg("camera_address"), nb::arg("calibration"), nb::arg("positions"),
             nb::arg("exposures_us"), nb::arg("write"), nb::arg("change_pass").none(), nb::arg("measured").none(),
             nb::arg("raw") = false, nb::arg("slide_output") = -1, nb::arg("trigger") = "pulse-width",
             nb::arg("readout_us") = 1000, nb::arg("retries") = 3, nb::arg("queue_depth") = 2,
             nb::arg("frame_timeout_ms") = 5000, nb::arg("match_tolerance_us") = 1000.0,
             nb::arg("gpio_trigger") = nb::none(), nb::arg("gpio_strobe") = nb::none())
        .def("run", &SequencerHandle::run,
             "Measure every position (GIL released): True when all are written, False when aborted.")
        .def("pause", &SequencerHandle::pause)
        .def("resume", &SequencerHandle::resume)
        .def("abort", &SequencerHandle::abort, "Stop after the current position (its write included).")
        .def("progress", &SequencerHandle::progress)
        .def("warnings", &SequencerHandle::warnings, "Take the queued warnings.");
    m.def(
        "check_trigger_lines",
        [](const LineSpec &trigger, const std::optional<LineSpec> &strobe) {
            fc_gpio_close(open_trigger_lines(trigger, strobe));
        },
        nb::arg("trigger"), nb::arg("strobe").none(),
        "Open and release the host's GPIO trigger (and strobe) line: raises the error naming a missing or busy one.");
}
