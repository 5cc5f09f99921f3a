// SPDX-License-Identifier: MIT
// Shared by every binding file: turn an fc_result into filtercam.errors' exception (the class chosen by the code's
// name from the one C table).
#pragma once
#include <nanobind/nanobind.h>

#include <string>

extern "C" {
#include "filtercam/result.h"
}

namespace fc_bind
{

namespace nb = nanobind;

// Raise the exception for rc with `info` (at least "message"); never returns.
[[noreturn]] inline void raise_result(fc_result rc, nb::dict info)
{
    nb::module_::import_("filtercam.errors").attr("raise_result")(static_cast<int>(rc), info);
    throw nb::python_error();
}

// Raise the exception for a failed call `what` (never returns): the message is "what: <the table's message>".
[[noreturn]] inline void raise_result(fc_result rc, const char *what)
{
    nb::dict info;
    info["message"] = std::string(what) + ": " + fc_result_message(rc);
    raise_result(rc, info);
}

inline void check(fc_result rc, const char *what)
{
    if (rc != FC_OK) {
        raise_result(rc, what);
    }
}

} // namespace fc_bind
