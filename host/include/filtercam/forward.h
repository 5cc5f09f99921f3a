/* The Setup-3 forward model: sensor irradiance E_mn(s, t) behind a filter, and the ground-truth projection L̃.
 * SPDX-License-Identifier: MIT
 *
 * Conventions: docs/theory.md (world frame, head positions x_m = x0 + m·h, sensor at z = −d, pixel centres).
 * The derivation, the integration method and its measured accuracy: docs/forward-model.md.
 *
 *   E_mn(s, t) = ∫∫ G · Φ′_mn(x, y) · L(x, y, a, b) dx dy,  a = (x_m + s − x)/d,  b = (y_n + t − y)/d,
 *   G = cos⁴θ/d² = cosθ_S·cosθ_M/R² (parallel planes).
 *
 * The filter of a head is the tensor product of two 1D profiles on unit spacing (fc_filter1d, basis.h), placed at
 * the head's centre and stretched by h, and scaled in one of three ways (fc_filter_scaling):
 *   DUAL          Φ′_mn(x, y) = fx(ξ/h)·fy(η/h)/h²  — the mathematical dual (mm⁻²); E in W·m⁻²·mm⁻² (theory §3);
 *   TRANSMISSION  T(ξ, η) = κ·fx(ξ/h)·fy(η/h) ∈ [0, 1] — a physical film; E in W·m⁻² (E_phys = κh²·E_dual);
 *   PINHOLE       Φ′ = δ at the filter centre (unit integral) — a pinhole camera, E = G·L, same units as DUAL.
 * Pixel values are the irradiance at the pixel centre (FC_PIXEL_CENTRE) or its average over the pixel area
 * (FC_PIXEL_AVERAGE: the box basis on M, what a sensor records).
 *
 * Ground truth: the coefficients of L̃ in the basis {Ψ} with the pixel box on M (theory §5, §6):
 *   EXACT  (Ψ = Φ_mn·Φ_kl/G, Eq. 5):   L_mnkl = (1/A_px) ∫∫_pixel ∫∫ G·Φ′_mn·L dx dy ds dt,
 *   APPROX (Ψ = Φ_mn·Φ_kl,  Sec. 3.3): L_mnkl = (1/A_px) ∫∫_pixel ∫∫ Φ′_mn·L dx dy ds dt,
 * computed along an independent route (over the emitter surface with the two-cosine kernel, or over the filter
 * with the pixel inside), not through the forward-irradiance code — see docs/forward-model.md §6.
 * All images are row-major, width × height (row index ↔ t, column index ↔ s), caller-owned.
 */
#ifndef FILTERCAM_FORWARD_H
#define FILTERCAM_FORWARD_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/basis.h"
#include "filtercam/geometry.h"
#include "filtercam/result.h"
#include "filtercam/source.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Most leaf sources (after flattening sums) one forward call handles. */
#define FC_FORWARD_MAX_LEAVES 256

/** How the filter profile is scaled (see the file comment). */
typedef enum fc_filter_scaling {
    FC_FILTER_DUAL = 0,
    FC_FILTER_TRANSMISSION = 1,
    FC_FILTER_PINHOLE = 2
} fc_filter_scaling;

/** The filter of a head. */
typedef struct fc_head_filter {
    const fc_filter1d *fx; /**< profile along ξ/h (unit spacing); ignored for PINHOLE */
    const fc_filter1d *fy; /**< profile along η/h; NULL: the same as fx */
    fc_filter_scaling scaling;
    double kappa; /**< TRANSMISSION: peak factor κ (> 0); T must stay within [0, 1] */
} fc_head_filter;

/** What a pixel value is. */
typedef enum fc_pixel_mode {
    FC_PIXEL_CENTRE = 0, /**< irradiance at the pixel centre */
    FC_PIXEL_AVERAGE = 1 /**< irradiance averaged over the pixel (box basis on M) */
} fc_pixel_mode;

/** Accuracy and speed settings of the forward model and the ground truth. */
typedef struct fc_forward_options {
    int32_t order; /**< Gauss–Legendre nodes per smooth piece on the filter (and emitter), per axis, 1..32 */
    fc_pixel_mode pixel;
    int32_t sub_order; /**< AVERAGE: Gauss–Legendre nodes per pixel axis, 1..32 */
    double tol;        /**< relative tolerance of adaptive refinement (filter and pixel), ≥ 0; 0 = off */
    int32_t max_depth; /**< bisection depth limit of the refinement, 0..30 */
    int32_t threads;   /**< worker threads for images, 1..256 */
    double image_tol;  /**< images (not PINHOLE): relative tolerance, against the image's largest value, of
                             interpolating between exactly computed pixels with every interpolated cell checked
                             against exact pixels (docs/forward-model.md §8), ≥ 0; 0 = every pixel computed */
} fc_forward_options;

/** Which basis {Ψ} the ground truth projects onto. */
typedef enum fc_gt_mode {
    FC_GT_EXACT = 0, /**< Ψ = Φ_mn(x, y)·Φ_kl(s, t)/G (paper Eq. 5) */
    FC_GT_APPROX = 1 /**< Ψ = Φ_mn(x, y)·Φ_kl(s, t) (paper Sec. 3.3) */
} fc_gt_mode;

/** Defaults: order 6, pixel centre, sub_order 3, tol 0, max_depth 12, threads 1, image_tol 1e-5. */
FC_API fc_result fc_forward_options_default(fc_forward_options *opt);

/** An open aperture profile: 1 on [−half_width, half_width) (unit spacing, > 0), one piece, into *out. */
FC_API fc_result fc_filter_open(double half_width, fc_filter1d *out);

/** Check a head filter (profiles valid; TRANSMISSION: κ > 0 and κ·fx·fy within [0, 1] at 9 points per piece
 *  pair of extremes): FC_OK, FC_ERR_NULL_ARGUMENT or FC_ERR_INVALID_ARGUMENT. */
FC_API fc_result fc_head_filter_validate(const fc_head_filter *filter);

/** E_mn at the sensor point (s, t) (mm, sensor-local) of head (m, n) into *irradiance (pixel mode ignored).
 *  FC_ERR_UNSUPPORTED for a point source seen through a PINHOLE (a delta on the sensor). */
FC_API fc_result fc_forward_irradiance_at(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                                          const fc_head_filter *filter, const fc_forward_options *opt, double s,
                                          double t, double *irradiance);

/** The sensor image of head (m, n) (0 ≤ m < nx, 0 ≤ n < ny) into out[0 .. width·height) (out_len ≥ that, else
 *  FC_ERR_CAPACITY). PINHOLE with a point source needs FC_PIXEL_AVERAGE (the delta lands in one pixel). */
FC_API fc_result fc_forward_image(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                                  const fc_head_filter *filter, const fc_forward_options *opt, double *out,
                                  size_t out_len);

/** Every head of the scan: out[((m·ny + n)·height + j)·width + i] — shape (nx, ny, height, width), the input
 *  layout of fc_reconstruct() — with out_len ≥ nx·ny·width·height. */
FC_API fc_result fc_forward_scan(const fc_source *src, const fc_scan_geometry *geom, const fc_head_filter *filter,
                                 const fc_forward_options *opt, double *out, size_t out_len);

/** Ground-truth coefficients L_mnkl of head (m, n) for every pixel (k, l) into out (layout of fc_forward_image).
 *  The filter must be DUAL (the paper's coefficients) or TRANSMISSION (the same, scaled by κh²); the pixel
 *  functional is always the box average; options: order, tol, max_depth, threads. */
FC_API fc_result fc_ground_truth_image(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                                       const fc_head_filter *filter, fc_gt_mode mode, const fc_forward_options *opt,
                                       double *out, size_t out_len);

/** Ground truth of every head of the scan, layout of fc_forward_scan(). */
FC_API fc_result fc_ground_truth_scan(const fc_source *src, const fc_scan_geometry *geom, const fc_head_filter *filter,
                                      fc_gt_mode mode, const fc_forward_options *opt, double *out, size_t out_len);

/** The geometric term two ways for the ray from sensor point q (z = −d) to filter point p (z = 0): *g_cos4 =
 *  cos⁴θ/d² and *g_two_cos = cosθ_S·cosθ_M/R² computed from the vectors (mm⁻²) — they agree for parallel planes. */
FC_API fc_result fc_geometric_term(const double p[3], const double q[3], double *g_cos4, double *g_two_cos);

#ifdef __cplusplus
}
#endif
#endif
