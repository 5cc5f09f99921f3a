// SPDX-License-Identifier: MIT
// filtercam._core binding of the calibration sequence (filtercam/calib_run.h): the camera opened by URI and
// configured here, the light switched by a GPIO relay (behind an interlock), the controller's auxiliary output, a
// Python callable, or — for "sim:" cameras — the simulated camera's own LED. The GIL is released during the run.
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bindings.hpp"
#include "calib_common.hpp"

extern "C" {
#include "filtercam/calib_run.h"
#include "filtercam/camera_sim.h"
#include "filtercam/gantry.h"
#include "filtercam/gpio.h"
}

namespace
{

using LineSpec = std::tuple<std::string, std::string, bool>; // chip, line name, active low

// The simulated light source: the simulated camera's default LED (camera_sim.h), switchable.
struct SimLamp {
    fc_source led{};
    double on_radiance = 0;
};

fc_result sim_lamp_switch(void *user, int on)
{
    auto *l = static_cast<SimLamp *>(user);
    l->led.u.led.l0 = on ? l->on_radiance : 0.0;
    return FC_OK;
}

// A Python callable as the light switch; a Python exception (Ctrl-C included) stops the sequence.
struct PyLamp {
    nb::object fn;
    std::optional<nb::python_error> error;
};

fc_result py_lamp_switch(void *user, int on)
{
    auto *l = static_cast<PyLamp *>(user);
    nb::gil_scoped_acquire acquire;
    try {
        if (PyErr_CheckSignals() != 0) {
            throw nb::python_error();
        }
        l->fn(on != 0);
        return FC_OK;
    } catch (nb::python_error &e) {
        if (!l->error) {
            l->error.emplace(std::move(e));
        }
        return FC_ERR_INTERRUPTED;
    }
}

// After every frame: a pending Ctrl-C (or other signal exception) stops the sequence, which switches the light off.
struct Signals {
    std::optional<nb::python_error> error;
};

fc_result check_signals(void *user, uint32_t, uint32_t)
{
    auto *s = static_cast<Signals *>(user);
    nb::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() == 0) {
        return FC_OK;
    }
    s->error.emplace(); // takes the pending exception
    return FC_ERR_INTERRUPTED;
}

// Open the camera: "sim:" with the switchable LED when asked, any URI otherwise.
fc_camera *open_camera(const std::string &uri, SimLamp *lamp)
{
    char err[512] = "";
    fc_camera *cam = nullptr;
    if (lamp) {
        if (uri.rfind("sim:", 0) != 0) {
            fc_calib_bind::fail(FC_ERR_INVALID_ARGUMENT, "the simulated light needs a sim: camera");
        }
        fc_sim_camera_config cfg;
        fc_calib_bind::check(fc_sim_camera_config_default(&cfg), "sim camera defaults");
        const size_t q = uri.find('?');
        fc_calib_bind::check(
            fc_sim_camera_config_parse(q == std::string::npos ? "" : uri.c_str() + q + 1, &cfg, err, sizeof err), err);
        const fc_pose pose = {.centre = {0, 0, 200}, .normal = {0, 0, -1}, .rotation = 0};
        fc_calib_bind::check(fc_source_led(&lamp->led, &pose, 1.0, 2.0, 1e-3), "simulated LED");
        lamp->on_radiance = lamp->led.u.led.l0;
        cfg.scene.source = &lamp->led;
        fc_calib_bind::check(fc_camera_open_sim(nullptr, &cfg, &cam, err, sizeof err), err);
    } else {
        fc_calib_bind::check(fc_camera_open(uri.c_str(), &cam, err, sizeof err), err);
    }
    return cam;
}

} // namespace

void bind_calib_run(nb::module_ &m)
{
    m.def(
        "calibrate_camera",
        [](const std::string &uri, uint32_t fourcc, uint32_t width, uint32_t height, std::vector<double> dark_exposures,
           uint32_t dark_frames, std::vector<double> flat_exposures, uint32_t flat_frames, double overexposed,
           double gain, double hot_sigmas, double dead_tolerance, double saturation_margin_dn, int32_t timeout_ms,
           std::optional<nb::object> light, bool sim_light, std::optional<LineSpec> gpio_relay,
           std::optional<LineSpec> gpio_interlock, uintptr_t gantry_address, uint32_t aux_mask) {
            const int sources = (light ? 1 : 0) + (sim_light ? 1 : 0) + (gpio_relay ? 1 : 0) + (gantry_address ? 1 : 0);
            if (sources != 1) {
                fc_calib_bind::fail(FC_ERR_INVALID_ARGUMENT,
                                    "give exactly one light switch: a callable, the simulated light, a GPIO relay or "
                                    "the controller's aux output");
            }
            SimLamp sim_lamp;
            PyLamp py_lamp;
            fc_gpio *gpio = nullptr;
            fc_aux_light aux{reinterpret_cast<fc_gantry *>(gantry_address), static_cast<uint8_t>(aux_mask)};
            fc_light_fn fn = nullptr;
            void *user = nullptr;
            char err[512] = "";
            if (gpio_relay) {
                fc_gpio_config gc{};
                gc.consumer = "filtercam calibrate";
                gc.lines[FC_GPIO_RELAY] = {std::get<0>(*gpio_relay).c_str(), std::get<1>(*gpio_relay).c_str(),
                                           std::get<2>(*gpio_relay)};
                if (gpio_interlock) {
                    gc.lines[FC_GPIO_INTERLOCK] = {std::get<0>(*gpio_interlock).c_str(),
                                                   std::get<1>(*gpio_interlock).c_str(), std::get<2>(*gpio_interlock)};
                }
                fc_calib_bind::check(fc_gpio_open(&gc, &gpio, err, sizeof err), err);
                fn = fc_gpio_light;
                user = gpio;
            } else if (gantry_address) {
                fn = fc_aux_light_set;
                user = &aux;
            } else if (sim_light) {
                fn = sim_lamp_switch;
                user = &sim_lamp;
            } else {
                py_lamp.fn = *light;
                fn = py_lamp_switch;
                user = &py_lamp;
            }
            fc_camera *cam = nullptr;
            try {
                cam = open_camera(uri, sim_light ? &sim_lamp : nullptr);
            } catch (...) {
                fc_gpio_close(gpio);
                throw;
            }
            fc_camera_config cc;
            fc_camera_config_init(&cc);
            cc.fourcc = fourcc;
            cc.width = width;
            cc.height = height;
            cc.gain = gain;
            cc.exposure_us = dark_exposures.empty() ? 1000.0 : dark_exposures[0] * 1e6;
            fc_result rc = fc_camera_configure(cam, &cc, nullptr);
            if (rc != FC_OK) {
                std::snprintf(err, sizeof err, "%s", fc_camera_last_error(cam));
            }
            Signals signals;
            const fc_calib_plan plan = {dark_exposures.data(),
                                        static_cast<uint32_t>(dark_exposures.size()),
                                        dark_frames,
                                        flat_exposures.data(),
                                        static_cast<uint32_t>(flat_exposures.size()),
                                        flat_frames,
                                        overexposed,
                                        gain,
                                        hot_sigmas,
                                        dead_tolerance,
                                        saturation_margin_dn,
                                        timeout_ms,
                                        check_signals,
                                        &signals};
            auto *cal = new fc_calib_bind::Calibration();
            fc_linearity lin{};
            if (rc == FC_OK) {
                nb::gil_scoped_release release;
                rc = fc_calibrate_camera(cam, &plan, fn, user, &cal->c, &lin, err, sizeof err);
            }
            fc_camera_close(cam);
            fc_gpio_close(gpio);
            if (rc != FC_OK) {
                delete cal;
                if (signals.error) {
                    throw *signals.error;
                }
                if (py_lamp.error) {
                    throw *py_lamp.error;
                }
                fc_calib_bind::fail(rc, std::string("calibrating ") + uri + ": " + err);
            }
            return std::make_tuple(cal, fc_calib_bind::linearity_dict(lin));
        },
        nb::arg("uri"), nb::kw_only(), nb::arg("fourcc") = 0, nb::arg("width") = 0, nb::arg("height") = 0,
        nb::arg("dark_exposures"), nb::arg("dark_frames"), nb::arg("flat_exposures"), nb::arg("flat_frames"),
        nb::arg("overexposed"), nb::arg("gain") = 1.0, nb::arg("hot_sigmas") = 8.0, nb::arg("dead_tolerance") = 0.5,
        nb::arg("saturation_margin_dn") = 4.0, nb::arg("timeout_ms") = 10000, nb::arg("light") = nb::none(),
        nb::arg("sim_light") = false, nb::arg("gpio_relay") = nb::none(), nb::arg("gpio_interlock") = nb::none(),
        nb::arg("gantry_address") = 0, nb::arg("aux_mask") = 0, nb::rv_policy::take_ownership,
        "Run the calibration sequence (calib_run.h) and fit: (Calibration, linearity dict)");
}
