// The C++ view of the installed headers: each must compile as C++ (extern "C" guards, no C-only constructs) and
// link against libfiltercam.so.
// SPDX-License-Identifier: MIT
#include <filtercam/basis.h>
#include <filtercam/device.h>
#include <filtercam/forward.h>
#include <filtercam/gantry.h>
#include <filtercam/geometry.h>
#include <filtercam/reconstruct.h>
#include <filtercam/result.h>
#include <filtercam/source.h>
#include <filtercam/transport.h>

#include <cstdio>
#include <string>

int main()
{
    const std::string name = fc_result_name(FC_ERR_NO_DEVICE);
    fc_gantry_options o;
    fc_gantry_options_init(&o);
    const bool ok =
        name == "FC_ERR_NO_DEVICE" && std::string(fc_result_message(FC_OK)) == "success" && o.size == sizeof o;
    if (!ok) {
        std::fprintf(stderr, "C++ consumer: unexpected result\n");
    }
    return ok ? 0 : 1;
}
