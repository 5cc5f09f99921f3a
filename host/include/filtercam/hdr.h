/* HDR per head position: merging an exposure bracket of raw frames into irradiance and its variance, choosing the
 * bracket automatically, and recovering the response of a non-linear camera (Debevec & Malik 1997).
 * SPDX-License-Identifier: MIT
 *
 * The estimator and its variance are derived in docs/hdr.md (noise model of calib.h, after Granados et al.,
 * CVPR 2010): each unsaturated sample gives an unbiased estimate x_ij = (v_ij − b_j − d_j·t_i)/(g·a_j·t_i) with
 *   Var x_ij = (t_i·(a_j·Φ_j + D_j) + σ_R²/g²) / (a_j²·t_i²);
 * the merge is Φ̂_j = Σ w_ij·x_ij / Σ w_ij with w_ij = 1/Var x_ij evaluated at the running estimate of Φ_j (so
 * the weights do not depend on the sample's own noise), and Var Φ̂_j = 1/Σ w_ij.
 * Images are row-major width × height of the calibration; strides are in elements; buffers are caller-owned.
 */
#ifndef FILTERCAM_HDR_H
#define FILTERCAM_HDR_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/calib.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Most frames one merge takes. */
#define FC_HDR_MAX_FRAMES 32

/** One raw frame of a bracket. */
typedef struct fc_hdr_frame {
    const uint16_t *data;
    size_t stride;     /**< elements between rows (≥ width) */
    double exposure_s; /**< exposure actually applied (> 0) */
} fc_hdr_frame;

/** Which implementation of the merge runs: the same estimator; their results differ in the last bits only. */
typedef enum fc_hdr_kernel {
    FC_HDR_KERNEL_AUTO = 0,     /**< AVX-512VL, else AVX2/FMA where the CPU has it, else the portable one */
    FC_HDR_KERNEL_PORTABLE = 1, /**< plain C (any CPU), exact divisions */
    FC_HDR_KERNEL_AVX2 = 2,     /**< x86-64 AVX2/FMA; FC_ERR_UNSUPPORTED on a CPU or build without it */
    FC_HDR_KERNEL_AVX512 = 3    /**< x86-64 AVX-512VL (with AVX2/FMA); FC_ERR_UNSUPPORTED without it */
} fc_hdr_kernel;

/** Merge settings. */
typedef struct fc_hdr_options {
    int32_t threads;          /**< worker threads, 1..256 */
    int32_t refinements;      /**< re-weightings at the running estimate after the first pass, 1..8 */
    double saturation_sigmas; /**< also drop a sample whose predicted value lies within this many σ of
                                     saturation, unless no shorter sample was kept (avoids truncation bias), ≥ 0 */
    double well_exposed_low;  /**< a sample is well exposed if its signal v − b is at least this fraction of
                                     the range saturation − b (for the statistics and the bracket), (0, 1) */
    double background;        /**< pixels whose merged irradiance is below this (e⁻/s) are background: not
                                     counted as underexposed, ≥ 0 */
    const float *response;    /**< NULL (linear camera) or a table raw code → linear DN (fc_hdr_response_table) */
    uint32_t response_size;   /**< entries of response (every raw code must be < response_size) */
    fc_hdr_kernel kernel;     /**< default FC_HDR_KERNEL_AUTO */
} fc_hdr_options;

/** Defaults: 1 thread, 1 refinement, 3 σ, well exposed from 2 % of the range, no background, linear camera. */
FC_API void fc_hdr_options_default(fc_hdr_options *opt);

/** What a merge found, for the caller and the bracket adaptation. */
typedef struct fc_hdr_stats {
    uint64_t pixels;       /**< pixels merged */
    uint64_t defective;    /**< pixels marked in the defect map (output NaN, variance +inf) */
    uint64_t saturated;    /**< good pixels saturated in every frame (output NaN, variance +inf) */
    uint64_t underexposed; /**< resolved pixels at or above the background whose best sample is below
                                     well_exposed_low */
} fc_hdr_stats;

/** Merge n frames: irradiance Φ̂ (photo-electrons per second of a unit-response pixel) and its variance into
 *  caller-owned float images (variance may be NULL). Pixels with no usable sample get NaN and +inf. stats may
 *  be NULL. Errors: FC_ERR_NULL_ARGUMENT, FC_ERR_INVALID_ARGUMENT (n, exposure, strides, options, calibration;
 *  err says which), FC_ERR_FORMAT (a raw code outside the response table). */
FC_API fc_result fc_hdr_merge(const fc_calibration *cal, const fc_hdr_frame *frames, uint32_t n,
                              const fc_hdr_options *opt, float *irradiance, float *variance, size_t out_stride,
                              fc_hdr_stats *stats, char *err, size_t errlen);

/** Camera limits and targets of the automatic bracket. */
typedef struct fc_bracket_config {
    double exposure_min_s, exposure_max_s; /**< what the camera can do */
    uint32_t max_frames;                   /**< 1..FC_HDR_MAX_FRAMES */
    double low, high;                      /**< a frame exposes a pixel well if its signal v − b lies in
                                                 [low, high]·(saturation − b); 0 < low < high < 1 */
    double background;                     /**< irradiance (e⁻/s) below which pixels need not be well exposed */
    double margin;                         /**< factor (≥ 1) by which the predicted irradiance range is widened
                                                 on both ends before planning (adaptation from the last position) */
} fc_bracket_config;

/** Defaults: 10 µs .. 10 s, 8 frames, low 0.02, high 0.8, no background, margin 2. */
FC_API void fc_bracket_config_default(fc_bracket_config *cfg);

/** Exposure times (ascending) that expose every irradiance in [phi_lo, phi_hi] (e⁻/s) well in at least one
 *  frame: geometric steps of ratio ≤ high/low between the shortest (brightest pixel at `high`) and the longest
 *  (darkest pixel at `low`). *covered is 1 if the camera limits and max_frames allowed the whole range. */
FC_API fc_result fc_bracket_plan(const fc_calibration *cal, const fc_bracket_config *cfg, double phi_lo, double phi_hi,
                                 double *times, uint32_t *n, int *covered);

/** The irradiance range to plan the next position's bracket from: the q-th and (1−q)-th quantiles of the resolved
 *  pixels of the last merge (0 ≤ q < 0.5), the low end raised to cfg->background, widened by cfg->margin. FC_ERR_NO_SOLUTION if no pixel was resolved. */
FC_API fc_result fc_bracket_predict(const fc_bracket_config *cfg, const float *irradiance, uint32_t width,
                                    uint32_t height, size_t stride, double q, double *phi_lo, double *phi_hi);

/** After a merge: the exposure to add so that every pixel is well exposed — shorter than the shortest if pixels
 *  saturated in every frame, longer than the longest if pixels were underexposed (ratio high/low, clamped to the
 *  camera). *add is 0 (and *time unchanged) if nothing is missing or the camera cannot go further. */
FC_API fc_result fc_bracket_extend(const fc_bracket_config *cfg, const double *times, uint32_t n,
                                   const fc_hdr_stats *stats, double *time, int *add);

/** Debevec–Malik response recovery: ln-exposure curve g(z) = ln f⁻¹(z) for z in [0, levels) from `pixels`
 *  sample positions in n frames of a static scene at known exposures, by least squares with hat weights and
 *  second-difference smoothness λ; g(levels/2) = 0 fixes the scale. codes[i][k] is the raw code of sample k in
 *  frame i (< levels). curve receives `levels` values. */
FC_API fc_result fc_hdr_response_recover(const uint16_t *const *codes, const double *exposures, uint32_t n,
                                         uint32_t pixels, uint32_t levels, double lambda, double *curve, char *err,
                                         size_t errlen);

/** Table raw code → linear DN for fc_hdr_options.response: exp(curve) scaled so that code `black` maps to black
 *  and code `white` to white (codes between them keep the recovered shape). */
FC_API fc_result fc_hdr_response_table(const double *curve, uint32_t levels, uint32_t black, uint32_t white,
                                       float *table);

#ifdef __cplusplus
}
#endif
#endif
