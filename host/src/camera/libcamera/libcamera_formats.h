/* libcamera's raw pixel formats (DRM fourcc + modifier) ↔ the V4L2 fourccs the camera API names formats by.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_LIBCAMERA_FORMATS_H
#define FILTERCAM_CAMERA_LIBCAMERA_FORMATS_H

#include <stdint.h>

#include "filtercam/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The format of libcamera's (fourcc, modifier) into *out; 0, or −1 if it is not a raw format handled here. */
int fc_libcamera_format(uint32_t lc_fourcc, uint64_t modifier, fc_camera_format *out);

/* The libcamera (fourcc, modifier) of a V4L2 fourcc; 0 or −1. */
int fc_libcamera_fourcc(uint32_t v4l2_fourcc, uint32_t *lc_fourcc, uint64_t *modifier);

#ifdef __cplusplus
}
#endif
#endif
