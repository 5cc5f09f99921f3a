/* SPDX-License-Identifier: MIT */
/* Mapping between filtercam's OpenEXR description and OpenEXRCore's, and error capture. */
#include <stdio.h>
#include <string.h>

#include "exr/exr_internal.h"

static _Thread_local fc_exr_errsink *tl_sink;

void fc_exr_capture_to(fc_exr_errsink *sink)
{
    if (sink) {
        sink->msg[0] = '\0';
    }
    tl_sink = sink;
}

void fc_exr_capture_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    if (tl_sink && tl_sink->msg[0] == '\0') {
        snprintf(tl_sink->msg, sizeof tl_sink->msg, "%s", msg ? msg : exr_get_default_error_message(code));
    }
}

bool fc_exr_is_required_attr(const char *name)
{
    /* the attributes every file must have, and the structural ones the library writes itself */
    static const char *const reserved[] = {"channels",
                                           "compression",
                                           "dataWindow",
                                           "displayWindow",
                                           "lineOrder",
                                           "pixelAspectRatio",
                                           "screenWindowCenter",
                                           "screenWindowWidth",
                                           "type",
                                           "name",
                                           "version",
                                           "chunkCount",
                                           "tiles"};
    for (size_t i = 0; i < sizeof reserved / sizeof reserved[0]; i++) {
        if (strcmp(name, reserved[i]) == 0) {
            return true;
        }
    }
    return false;
}

exr_pixel_type_t fc_exr_pixel_type(fc_exr_type t)
{
    return t == FC_EXR_UINT ? EXR_PIXEL_UINT : t == FC_EXR_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
}

exr_compression_t fc_exr_core_compression(fc_exr_compression c)
{
    switch (c) {
    case FC_EXR_NONE:
        return EXR_COMPRESSION_NONE;
    case FC_EXR_RLE:
        return EXR_COMPRESSION_RLE;
    case FC_EXR_ZIPS:
        return EXR_COMPRESSION_ZIPS;
    case FC_EXR_PIZ:
        return EXR_COMPRESSION_PIZ;
    case FC_EXR_ZIP:
    default:
        return EXR_COMPRESSION_ZIP;
    }
}

const char *fc_exr_reason(const fc_exr_errsink *sink, exr_result_t rc)
{
    return sink->msg[0] ? sink->msg : exr_get_default_error_message(rc);
}
