/* The calibration's maps in the SIMD merge kernels' layout, derived once per calibration and kept with it
 * (fc_calibration.merge_maps), so that a merge reads 12 bytes of calibration per pixel instead of 13 and
 * neither multiplies the flat field by the gain nor converts the defect map (docs/hdr.md §2.5).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_HDR_MERGE_MAPS_H
#define FILTERCAM_HDR_MERGE_MAPS_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/calib.h"

/* Three planes, each the first width − width mod 8 pixels of every row (the pixels after them go through the portable
 * kernel, which reads the calibration itself), row after row: */
enum {
    HDR_GROUP = 8,       /* pixels per vector: a plane's rows hold whole groups only */
    HDR_PLANE_BLACK = 0, /* b_j, DN */
    HDR_PLANE_DARK = 1,  /* d_j, DN/s */
    HDR_PLANE_GA = 2,    /* g·a_j; NaN where the pixel is defective */
    HDR_PLANES = 3
};

/* Floats per plane of cal. */
static inline size_t hdr_merge_maps_plane(const fc_calibration *cal)
{
    return (size_t)cal->height * (cal->width / HDR_GROUP * HDR_GROUP);
}

typedef struct hdr_merge_maps hdr_merge_maps;

/* The planes of cal for the gain g (as the kernels hold it), or NULL when out of memory. They are cal's cached ones
 * when those were derived from the same gain, size, map pointers and revision; otherwise
 * derived now, and cached unless another merge is using the cached ones. *held is for hdr_merge_maps_release. */
const float *hdr_merge_maps_acquire(const fc_calibration *cal, float g, hdr_merge_maps **held);

/* The merge is done with them (planes not cached are freed). */
void hdr_merge_maps_release(hdr_merge_maps *held);

#endif
