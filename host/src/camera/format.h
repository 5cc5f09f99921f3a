/* Raw pixel formats of the camera backends (by V4L2 fourcc) and the unpacking of MIPI CSI-2 packed rows.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_FORMAT_H
#define FILTERCAM_CAMERA_FORMAT_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Look up a raw format by fourcc and fill *out (sizes zeroed); 0 on success, -1 if not a raw format we handle. */
int fc_format_lookup(uint32_t fourcc, fc_camera_format *out);

/* Look up by printable name ("Y10", "pRAA", "SRGGB12", …); 0 or -1. */
int fc_format_lookup_name(const char *name, fc_camera_format *out);

/* The i-th known raw format (for enumeration by the simulator and libcamera); -1 past the end. */
int fc_format_at(size_t i, fc_camera_format *out);

/* Smallest bytes per line of a row of `width` samples on the wire. */
size_t fc_format_min_stride(const fc_camera_format *f, uint32_t width);

/* Bytes per delivered sample (1, 2 or 4). */
uint32_t fc_format_sample_bytes(const fc_camera_format *f);

/* Samples per packing group: 4 for MIPI RAW10/RAW14, 2 for RAW12, 1 for unpacked formats. Widths are multiples. */
uint32_t fc_format_group(const fc_camera_format *f);

/* Unpack one MIPI-packed row of `width` samples (a multiple of the group) into LSB-aligned 16-bit samples. */
void fc_unpack_mipi_row(uint32_t bits, const uint8_t *src, uint16_t *dst, uint32_t width);

/* Printable name of a fourcc (4 characters, trailing spaces removed) into buf[8]. */
void fc_fourcc_name(uint32_t fourcc, char buf[8]);

#ifdef __cplusplus
}
#endif
#endif
