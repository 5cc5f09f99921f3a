/* Shared by the OpenEXR writer and reader: type and compression mapping, the required attribute names, the
 * error capture of an OpenEXRCore context.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_EXR_INTERNAL_H
#define FILTERCAM_EXR_INTERNAL_H

#include <openexr.h>
#include <stdbool.h>

#include "filtercam/exr.h"

/* The library's last error message for one context (its error handler writes here through user_data). */
typedef struct fc_exr_errsink {
    char msg[256];
} fc_exr_errsink;

/* Error handler for exr_context_initializer_t: keeps the first message in the calling thread's current sink.
 * (The handler cannot ask the context for its user data: the library calls it with the context locked.) */
void fc_exr_capture_error(exr_const_context_t ctxt, exr_result_t code, const char *msg);
/* Make `sink` (cleared) the calling thread's current sink for the library calls that follow; NULL ends it. */
void fc_exr_capture_to(fc_exr_errsink *sink);

/* The user type names of the two 64-bit vectors. */
#define FC_EXR_INT64_VECTOR  "int64Vector"
#define FC_EXR_DOUBLE_VECTOR "doubleVector"

/* A name the library manages: required attributes and the structural ones (type, name, version, ...). */
bool fc_exr_is_required_attr(const char *name);
exr_pixel_type_t fc_exr_pixel_type(fc_exr_type t);
exr_compression_t fc_exr_core_compression(fc_exr_compression c);
/* The message of `msg` if the library left one, else the library's text for `rc`. */
const char *fc_exr_reason(const fc_exr_errsink *sink, exr_result_t rc);

#endif
