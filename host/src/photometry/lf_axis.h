/* One axis of a sampled light field: the interpolation basis of its samples, and locating a coordinate in it.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_PHOTOMETRY_LF_AXIS_H
#define FILTERCAM_PHOTOMETRY_LF_AXIS_H

#include <stdint.h>

#include "filtercam/photometry.h"

/* φ_k(u) of sample k among n, u = (c − c_k)/step: the hat of linear interpolation, 1 in the outer half cell of
 * the first and last sample, 0 outside the sampled box. Its left and right halves each integrate to ½. */
double lf_axis_phi(int32_t k, int32_t n, double u);

/* Extent of φ_k to the left and right of its sample, in steps (½ at the box edge, else 1). */
double lf_axis_extent_left(int32_t k);
double lf_axis_extent_right(int32_t k, int32_t n);

/* Locate coordinate c on an axis (origin o, step s, n samples): 0 if outside the box; else 1 with *i0 and the
 * weight *t of sample *i0 + 1 (t = 0 in the clamped outer half cells, so *i0 + 1 is used only when t > 0). */
int lf_axis_locate(double c, double o, double s, int32_t n, int32_t *i0, double *t);

/* A u ∈ supp φ_k drawn with density φ_k from three uniforms in [0, 1). */
double lf_axis_sample(int32_t k, int32_t n, double r_side, double r);

/* cos⁴θ = (1 + a² + b²)⁻² of the slopes (a, b). */
static inline double lf_cos4(double a, double b)
{
    const double q = 1.0 + a * a + b * b;
    return 1.0 / (q * q);
}

/* Number of samples of a view. */
static inline int64_t lf_count(const fc_lf_view *lf)
{
    return (int64_t)lf->nx * lf->ny * lf->nb * lf->na;
}

#endif
