// SPDX-License-Identifier: MIT
// Declarations of the per-area binding functions that module.cpp calls.
#pragma once
#include <nanobind/nanobind.h>

namespace nb = nanobind;

void bind_protocol(nb::module_ &m); // protocol.cpp

void bind_optics_basis(nb::module_ &m);       // optics_basis.cpp
void bind_optics_reconstruct(nb::module_ &m); // optics_reconstruct.cpp
void bind_optics_forward(nb::module_ &m);     // optics_forward.cpp
void bind_gantry(nb::module_ &m);             // gantry.cpp
void bind_result(nb::module_ &m);             // result.cpp
void bind_hdr(nb::module_ &m);                // hdr.cpp
void bind_calib_run(nb::module_ &m);          // calib_run.cpp
void bind_camera(nb::module_ &m);             // camera.cpp
void bind_photometry(nb::module_ &m);         // photometry.cpp
void bind_exr(nb::module_ &m);                // exr.cpp
void bind_journal(nb::module_ &m);            // journal.cpp
void bind_sequencer(nb::module_ &m);          // seq.cpp
