/* Light-field reconstruction over a whole Setup-3 scan: exact (paper Eq. 7) and approximate (Eq. 11–12), with
 * variance propagation; multithreaded, deterministic. The algorithm and its output convention: docs/bases.md §5–6.
 * SPDX-License-Identifier: MIT
 *
 * Input: the stack E[m][n][row][col] of sensor images (float32, one per head position, W·m⁻²·mm⁻² in the
 * normalisation of docs/theory.md §3), where a pixel value is the pixel-area AVERAGE of the irradiance — i.e. the
 * coefficient of the box basis on the pixel grid. Optionally a per-pixel variance in the same layout.
 * Output: samples of the reconstructed light field L̃ (W·m⁻²·sr⁻¹) on (positions × directions):
 *   L[P][Q][j][i] = L̃(x_P, y_Q, a_i, b_j),  x_P = out_x0 + P·out_step_x,  a_i = s_i/d,  b_j = t_j/d,
 * i.e. VALUES of L̃ at the ray through output position (x_P, y_Q) towards pixel centre (i, j) of a sensor centred
 * there — not basis coefficients (for non-interpolating bases the two differ; docs/bases.md §6 says how to get one
 * from the other). Exact mode:  L̃ = d²(1 + a² + b²)² · Σ_mn Φ_m(x_P) Φ_n(y_Q) Ê_mn(s_i + x_P − x_m, t_j + y_Q − y_n);
 * approximate mode: the same sum of Ê′_mn = Ê_mn / G(filter-centre direction of the pixel) with no outer factor.
 * Ê is the image in the sensor-plane basis (box: the pixel containing the point; others after deconvolution).
 *
 * Arrays are caller-owned views with explicit strides in ELEMENTS (not bytes), any sign, as in OpenEXRCore.
 */
#ifndef FILTERCAM_RECONSTRUCT_H
#define FILTERCAM_RECONSTRUCT_H

#include <stdint.h>

#include "filtercam/basis.h"
#include "filtercam/geometry.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A read-only 4D float32 array: element [i0][i1][i2][i3] at data[Σ_k i_k·stride[k]]. */
typedef struct fc_view4f {
    const float *data;
    int64_t shape[4];
    int64_t stride[4]; /**< in elements */
} fc_view4f;

/** A writable 4D float32 array (same addressing as fc_view4f). */
typedef struct fc_view4f_mut {
    float *data;
    int64_t shape[4];
    int64_t stride[4]; /**< in elements */
} fc_view4f_mut;

/** Exact (Eq. 7, basis Ψ with the 1/G factor) or approximate (Eq. 11–12, tensor-product Ψ) reconstruction. */
typedef enum fc_recon_mode { FC_RECON_EXACT = 0, FC_RECON_APPROX = 1 } fc_recon_mode;

/** What to do with an output sample that needs a measurement the scan does not have (a head outside the grid,
 *  or a sensor point outside a head's sensor, with non-zero weight). */
typedef enum fc_recon_edge {
    FC_EDGE_NAN = 0, /**< the sample (and its variance) is NaN: undetermined (default; docs/theory.md §5) */
    FC_EDGE_ZERO = 1 /**< missing measurements count as 0 (correct only if no light arrives there) */
} fc_recon_edge;

/** Parameters of fc_reconstruct(); start from fc_recon_default_params(). */
typedef struct fc_recon_params {
    fc_recon_mode mode;
    fc_basis_kind basis;        /**< Φ on S, the reconstruction basis the filters Φ′ are dual to */
    fc_dual_spec dual;          /**< the dual that was measured with — metadata only (the reconstruction needs
                                     only Φ; biorthogonality makes the result independent of which dual) */
    fc_basis_kind sensor_basis; /**< Φ^M on the pixel grid: FC_BASIS_BOX (pixel value = coefficient, default) or
                                     another basis (coefficients by deconvolution of the pixel averages) */
    int32_t threads;            /**< worker threads, ≥ 1; results do not depend on it */
    fc_recon_edge edge;
    double out_x0, out_y0;         /**< first output position on S, mm */
    double out_step_x, out_step_y; /**< output position spacing, mm (> 0) */
    int32_t out_nx, out_ny;        /**< number of output positions (≥ 1) */
} fc_recon_params;

/** Metadata describing the output arrays of fc_reconstruct(). */
typedef struct fc_lightfield_meta {
    double pos_x0, pos_y0, pos_step_x, pos_step_y; /**< x_P = pos_x0 + P·pos_step_x, y_Q likewise (mm) */
    int32_t pos_nx, pos_ny;
    double dir_a0, dir_b0, dir_step_a, dir_step_b; /**< a_i = dir_a0 + i·dir_step_a = s_i/d; b_j likewise */
    int32_t dir_na, dir_nb;                        /**< = sensor width, height */
    double d;                                      /**< mm */
    fc_recon_mode mode;
    fc_basis_kind basis, sensor_basis;
} fc_lightfield_meta;

/** Defaults for geometry g: exact mode, hat basis with its default dual, box sensor basis, 1 thread, NaN edges,
 *  output positions = the head grid. */
FC_API fc_result fc_recon_default_params(const fc_scan_geometry *g, fc_recon_params *p);

/** Fill *meta for a reconstruction of g with p (checks both). */
FC_API fc_result fc_recon_meta(const fc_scan_geometry *g, const fc_recon_params *p, fc_lightfield_meta *meta);

/** Reconstruct the light field. e: shape (nx, ny, height, width); e_var: NULL or same shape (per-pixel variance,
 *  pixels independent); out: shape (out_nx, out_ny, height, width); out_var: NULL, or same shape as out, receives
 *  Var L̃ = Σ w²σ² (requires e_var; marginal variances only — covariances between output samples are not
 *  reported; a non-box sensor basis with variance is FC_ERR_UNSUPPORTED). Output memory must not overlap input. */
FC_API fc_result fc_reconstruct(const fc_scan_geometry *g, const fc_recon_params *p, const fc_view4f *e,
                                const fc_view4f *e_var, fc_view4f_mut *out, fc_view4f_mut *out_var);

#ifdef __cplusplus
}
#endif
#endif
