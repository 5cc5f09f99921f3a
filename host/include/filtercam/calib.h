/* Camera calibration: the sensor's noise model and per-pixel maps (black, dark current, flat field, defects),
 * built from dark and flat frames and applied to raw frames.
 * SPDX-License-Identifier: MIT
 *
 * Model (docs/hdr.md §1, after Granados et al., CVPR 2010): pixel j exposed for t seconds to irradiance Φ_j
 * (photo-electrons per second of a pixel with unit response) records the raw value
 *   v_j = b_j + g·(N_j + n_d,j) + r_j,   N_j ~ Poisson(a_j·Φ_j·t),  n_d,j ~ Poisson(D_j·t),  r_j ~ N(0, σ_R²)
 * with black level b_j (DN, offset + DSNU), conversion gain g (DN per electron), flat-field response a_j (PRNU,
 * mean 1 over good pixels), dark current D_j (here stored as d_j = g·D_j in DN/s) and read noise σ_R (DN,
 * including ADC quantisation 1/12 DN²). Values ≥ saturation are clipped by the sensor or the ADC.
 * Images are row-major width × height, caller-owned unless they belong to an fc_calibration made by
 * fc_calibration_init (then fc_calibration_free releases them).
 */
#ifndef FILTERCAM_CALIB_H
#define FILTERCAM_CALIB_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Defect classes in the defect map (bits; 0 = good). */
enum {
    FC_DEFECT_HOT = 1,  /**< dark current or black level far above the sensor's distribution */
    FC_DEFECT_DEAD = 2, /**< response far below (or above) the flat field's distribution */
    FC_DEFECT_NOISY = 4 /**< temporal noise in the dark far above the read noise */
};

/** Calibration of one camera at one gain setting. */
typedef struct fc_calibration {
    uint32_t width, height;
    double gain;       /**< g: DN per photo-electron (> 0) */
    double read_noise; /**< σ_R: temporal noise in the dark at zero exposure, DN (≥ 0) */
    double saturation; /**< raw values ≥ this are treated as saturated, DN */
    float *black;      /**< b_j, DN */
    float *dark_rate;  /**< d_j = g·D_j, DN per second */
    float *flat;       /**< a_j, dimensionless, mean 1 over good pixels */
    uint8_t *defect;   /**< FC_DEFECT_* bits, 0 = good */
    char id[64];       /**< identifier of this calibration (set by the caller or fc_calibration_set_id) */
} fc_calibration;

/** Allocate the maps of a width × height calibration: black = black_level, dark = 0, flat = 1, no defects;
 *  gain 1, read noise 0, saturation 65535. FC_ERR_INVALID_ARGUMENT for an empty size, FC_ERR_NO_MEMORY. */
FC_API fc_result fc_calibration_init(fc_calibration *cal, uint32_t width, uint32_t height, double black_level);

/** Release the maps allocated by fc_calibration_init (the struct is zeroed; safe on a zeroed struct). */
FC_API void fc_calibration_free(fc_calibration *cal);

/** Check that the scalars are in range and the maps present; describe the first problem in err. */
FC_API fc_result fc_calibration_check(const fc_calibration *cal, char *err, size_t errlen);

/** Apply the calibration to one raw frame: out_j = (v_j − b_j − d_j·t)/(g·a_j·t), the irradiance estimate in
 *  photo-electrons per second; NaN where the pixel is defective or the sample saturated. stride in elements. */
FC_API fc_result fc_calibration_apply(const fc_calibration *cal, const uint16_t *raw, size_t raw_stride,
                                      double exposure_s, float *out, size_t out_stride);

/** One raw frame of a calibration series (row-major, width × height of the calibration, stride in elements). */
typedef struct fc_calib_frame {
    const uint16_t *data;
    size_t stride;
    double exposure_s;
} fc_calib_frame;

/** Fit black and dark current per pixel from dark frames (light off) at ≥ 2 distinct exposure times, by least
 *  squares of v = b_j + d_j·t. With ≥ 2 frames at one exposure, the read noise is the temporal noise of the
 *  pairs at the shortest exposure (var(v₁ − v₂)/2, averaged over pixels) and noisy pixels are marked.
 *  Hot pixels (d_j or b_j above median + hot_sigmas·robust σ) are marked FC_DEFECT_HOT. */
FC_API fc_result fc_calibration_fit_dark(fc_calibration *cal, const fc_calib_frame *frames, uint32_t count,
                                         double hot_sigmas, char *err, size_t errlen);

/** Result of the photon-transfer and linearity analysis of flat frames. */
typedef struct fc_linearity {
    uint32_t levels;          /**< distinct exposure times analysed */
    double slope_dn_per_s;    /**< mean dark-corrected signal per second (least-squares line through 0) */
    double max_rel_deviation; /**< max |signal − slope·t| / (slope·t) over the levels below saturation */
    double gain;              /**< g from the photon transfer curve (variance of pair differences vs mean) */
} fc_linearity;

/** Flat field from frames of a uniform source (light on) at ≥ 1 exposure times, after fit_dark: a_j is the
 *  dark-corrected mean at the brightest unsaturated level normalised to mean 1 over good pixels; pixels with
 *  a_j outside [1 − dead_tolerance, 1 + dead_tolerance] are marked FC_DEFECT_DEAD. With ≥ 2 frames per level
 *  the gain comes from the photon transfer curve (and is stored in cal->gain), and the mean signal per level
 *  gives the linearity check (lin may be NULL). */
FC_API fc_result fc_calibration_fit_flat(fc_calibration *cal, const fc_calib_frame *frames, uint32_t count,
                                         double dead_tolerance, fc_linearity *lin, char *err, size_t errlen);

/** Saturation level from an overexposed frame: the lowest clip level among good pixels (the 0.1 % quantile of
 *  the values of those that respond — above half the median; dead pixels do not clip) less `margin_dn`. */
FC_API fc_result fc_calibration_fit_saturation(fc_calibration *cal, const fc_calib_frame *overexposed, double margin_dn,
                                               char *err, size_t errlen);

/** Version of the calibration file format written by fc_calibration_save (stored in the file). */
#define FC_CALIBRATION_FORMAT 1

/** Set cal->id to "cal-" followed by 16 hex digits of a hash of the maps and scalars: a content id, so that a
 *  data set can record which calibration its frames were corrected with. */
FC_API void fc_calibration_set_id(fc_calibration *cal);

/** Store the calibration as an OpenEXR file (channels black, dark_rate, flat as FLOAT, defect as UINT; the scalars,
 *  id and format version as header attributes — the file alone is complete) and a JSON sidecar next to it (the
 *  path with ".json" for ".exr": id, format, size, scalars, and the members of `extra_json` — a JSON object's
 *  text or NULL — such as the linearity check and where the frames came from). Both are written atomically; the
 *  id is set first if empty. FC_ERR_INVALID_ARGUMENT if the path does not end in ".exr". */
FC_API fc_result fc_calibration_save(fc_calibration *cal, const char *exr_path, const char *extra_json, char *err,
                                     size_t errlen);

/** Load a calibration written by fc_calibration_save (allocates like fc_calibration_init; free with
 *  fc_calibration_free). FC_ERR_FORMAT (message naming the file and what is wrong) for another kind of file, a
 *  newer format version, or missing channels and attributes. */
FC_API fc_result fc_calibration_load(fc_calibration *cal, const char *exr_path, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
