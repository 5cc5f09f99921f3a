/* Photometry out of a light field: flux, near-field illuminance at points, importance-sampled rays.
 * SPDX-License-Identifier: MIT
 *
 * The light field is the reconstruction's output (reconstruct.h) on position × direction: samples
 *   L[P][Q][j][i] = L(x_P, y_Q, a_i, b_j),  x_P = x0 + P·dx, y_Q = y0 + Q·dy, a_i = a0 + i·da, b_j = b0 + j·db,
 * (x, y) on S (z = 0, mm), (a, b) the ray's slopes (it travels along (a, b, −1)), L in W·m⁻²·sr⁻¹ (or cd/m²).
 * Between samples the radiance is the quadrilinear interpolant of the samples, constant in the outer half cells
 * and zero outside [origin − step/2, origin + (n − ½)·step] in every coordinate — the convention of
 * FC_SOURCE_LIGHTFIELD with FC_INTERP_LINEAR (source.h), so the forward model integrates the same function
 * independently. Derivations: docs/photometry.md.
 */
#ifndef FILTERCAM_PHOTOMETRY_H
#define FILTERCAM_PHOTOMETRY_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A read-only light field: C-contiguous float32 arrays of shape (nx, ny, nb, na), a fastest. */
typedef struct fc_lf_view {
    const float *values;   /**< radiance samples (finite) */
    const float *variance; /**< NULL, or per-sample variance (finite, ≥ 0), samples independent */
    int32_t nx, ny, nb, na;
    double x0, y0, dx, dy; /**< positions on S, mm (steps > 0) */
    double a0, b0, da, db; /**< slopes (steps > 0) */
} fc_lf_view;

/** Check a light field view: FC_OK, FC_ERR_NULL_ARGUMENT or FC_ERR_INVALID_ARGUMENT (message in err). */
FC_API fc_result fc_lf_validate(const fc_lf_view *lf, char *err, size_t errlen);

/** Flux through S of the interpolant, Φ = ∫∫∫∫ L cos⁴θ da db dx dy (in W for radiance in W·m⁻²·sr⁻¹: the mm²
 *  of dx dy are converted), into *flux, and its variance into *flux_var (NULL allowed; requires variance).
 *  weights: NULL or na·nb doubles receiving W_ij = ∫∫ φ_i(a) φ_j(b) cos⁴θ da db, the exact direction weight of
 *  sample (i, j) (Gauss–Legendre on each linear piece). */
FC_API fc_result fc_lf_flux(const fc_lf_view *lf, double *flux, double *flux_var, double *weights);

/** Illuminance on a surface element of unit normal `normal` (its front faces the incoming light) at each of
 *  `count` points (xyz, mm, every z < 0: downstream of S), E = ∫ L cosθ_r dω over the rays from S, in W/m² (lux
 *  for cd/m²): a quadrature over positions with `oversample` ≥ 1 sub-samples per position step and axis
 *  (1: the samples' own positions), exact in direction for the interpolant. e: count doubles; e_var: NULL or
 *  count doubles receiving Var E = Σ_s w_s²σ_s² (requires variance). threads ≥ 1; results do not depend on it. */
FC_API fc_result fc_lf_illuminance(const fc_lf_view *lf, const double *points, size_t count, const double normal[3],
                                   int32_t oversample, int32_t threads, double *e, double *e_var);

/** Draw `count` ≥ 1 rays importance-sampled from max(L, 0)·cos⁴θ (the flux density on S): rays[7·k ..] =
 *  x, y, z (mm: the crossing of S moved back along the ray to the plane z = origin_z ≥ 0), kx, ky, kz (unit
 *  direction of travel), flux (= *total_flux / count, so the rays carry exactly the light field's flux).
 *  *total_flux receives Φ (fc_lf_flux); *negative_flux the flux of the negative samples left out of the
 *  distribution (≤ 0; may be NULL). Deterministic for a given seed, whatever `threads`. FC_ERR_INVALID_ARGUMENT
 *  if count is 0, the light field carries no positive flux or has more than 2³² samples. */
FC_API fc_result fc_lf_sample_rays(const fc_lf_view *lf, uint64_t count, uint64_t seed, double origin_z,
                                   int32_t threads, float *rays, double *total_flux, double *negative_flux);

#ifdef __cplusplus
}
#endif
#endif
