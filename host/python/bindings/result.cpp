// SPDX-License-Identifier: MIT
// filtercam._core bindings of the one result-code table (filtercam/result.h), which filtercam.errors maps by name.
#include <nanobind/nanobind.h>

#include "bindings.hpp"

using namespace nb::literals;

extern "C" {
#include "filtercam/result.h"
}

void bind_result(nb::module_ &m)
{
    m.def(
        "result_info",
        [](int rc) { return nb::make_tuple(fc_result_name(rc), fc_result_message(rc), fc_result_remedy(rc)); }, "rc"_a,
        "(name, message, remedy) of an fc_result: a host-side code (< 0) or a protocol refusal (> 0).");
    m.def(
        "result_codes",
        [] {
            nb::list l;
            for (int rc = FC_OK; rc >= FC_ERR_LAST_; rc--) {
                l.append(nb::make_tuple(rc, fc_result_name(rc), fc_result_message(rc), fc_result_remedy(rc)));
            }
            return l;
        },
        "The host-side result codes: (code, name, message, remedy) for FC_OK and every FC_ERR_*.");
}
