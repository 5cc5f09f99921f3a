/* The flat field and the defect map as one map for the SIMD merge kernels — g·a_j, NaN where the pixel is defective,
 * row-major like the calibration's maps — derived once per calibration and kept with it (fc_calibration.merge_maps),
 * so that a merge reads 12 bytes of calibration per pixel instead of 13 and neither multiplies the flat field by the
 * gain nor converts the defect map (docs/hdr.md §2.5).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_HDR_MERGE_MAPS_H
#define FILTERCAM_HDR_MERGE_MAPS_H

#include "filtercam/calib.h"

typedef struct hdr_merge_maps hdr_merge_maps;

/* The g·a map of cal for the gain g (as the kernels hold it), or NULL when out of memory. It is cal's cached one when
 * that was derived from the same gain, size, map pointers and revision; otherwise
 * derived now, and cached unless another merge is using the cached one. *held is for hdr_merge_maps_release. */
const float *hdr_merge_maps_acquire(const fc_calibration *cal, float g, hdr_merge_maps **held);

/* The merge is done with them (a map not cached is freed). */
void hdr_merge_maps_release(hdr_merge_maps *held);

#endif
