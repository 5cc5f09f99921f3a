// SPDX-License-Identifier: MIT
// filtercam._core: the one extension module; each area binds its part of the C API from its own file.
#include "bindings.hpp"

NB_MODULE(_core, m)
{
    m.doc() = "Bindings of libfiltercam (protocol codec, optics, device layer)";
    bind_protocol(m);
    bind_optics_basis(m);
    bind_optics_reconstruct(m);
    bind_optics_forward(m);
    bind_gantry(m);
    bind_result(m);
    bind_hdr(m);
    bind_calib_run(m);
    bind_camera(m);
    bind_photometry(m);
    bind_exr(m);
    bind_journal(m);
    bind_sequencer(m);
}
