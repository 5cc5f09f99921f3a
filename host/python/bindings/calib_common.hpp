// SPDX-License-Identifier: MIT
// Shared by hdr.cpp and calib_run.cpp: the Calibration owner and fc_result → filtercam exception.
#pragma once
#include <nanobind/nanobind.h>

#include <string>

extern "C" {
#include "filtercam/calib.h"
}

namespace fc_calib_bind
{

namespace nb = nanobind;

// Raise the filtercam exception for rc with the C message: input errors are InputError, the rest FiltercamError.
[[noreturn]] inline void fail(fc_result rc, const std::string &msg)
{
    const bool input = rc == FC_ERR_NULL_ARGUMENT || rc == FC_ERR_INVALID_ARGUMENT || rc == FC_ERR_CAPACITY ||
                       rc == FC_ERR_FORMAT || rc == FC_ERR_NO_SOLUTION;
    nb::object errors = nb::module_::import_("filtercam.errors");
    const std::string text = msg.empty() ? std::string(fc_result_message(rc)) : msg;
    PyErr_SetString(errors.attr(input ? "InputError" : "FiltercamError").ptr(), text.c_str());
    throw nb::python_error();
}

inline void check(fc_result rc, const char *err)
{
    if (rc != FC_OK) {
        fail(rc, err ? err : "");
    }
}

// The Python Calibration: owns the fc_calibration and its maps.
struct Calibration {
    fc_calibration c{};
    Calibration(uint32_t w, uint32_t h, double black)
    {
        check(fc_calibration_init(&c, w, h, black), "calibration size must be positive");
    }
    Calibration() = default;
    ~Calibration()
    {
        fc_calibration_free(&c);
    }
    Calibration(const Calibration &) = delete;
    Calibration &operator=(const Calibration &) = delete;
};

// The linearity check as a dict (levels, slope_dn_per_s, max_rel_deviation, gain).
inline nb::dict linearity_dict(const fc_linearity &lin)
{
    nb::dict d;
    d["levels"] = lin.levels;
    d["slope_dn_per_s"] = lin.slope_dn_per_s;
    d["max_rel_deviation"] = lin.max_rel_deviation;
    d["gain"] = lin.gain;
    return d;
}

} // namespace fc_calib_bind
