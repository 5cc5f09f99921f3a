/* The image-sensor model of the simulated camera: irradiance in, raw DN out, seeded and bit-identical.
 * SPDX-License-Identifier: MIT
 *
 * Per pixel (i, j), exposure t (s), linear analogue gain G, photon energy hν = h·c/λ, pixel area A (docs/camera.md):
 *   photons        Nₚ   = E_ij · A · t / (hν)                                  (E in W/m², A in m²)
 *   mean electrons μ    = QE · (1 + PRNU_ij) · Nₚ + D_ij · t                   D_ij = D·(1 + DSNU_ij), hot: D_hot
 *   electrons      n    = min(Poisson(μ), full_well)                           shot noise, full-well clipping
 *   signal (DN)    y    = K · G · (n + N(0, σ_read²))                          K = conversion gain DN/e⁻ at G = 1
 *   response       y'   = W · (y / W)^γ  for y > 0 (γ = 1: linear),            W = 2^bits − 1 − black
 *   output         DN   = clamp(round(black + y'), 0, 2^bits − 1)              ADC quantisation and saturation
 *   dead pixels    DN   = black (no response)
 * PRNU_ij ~ N(0, prnu²) and DSNU_ij ~ N(0, dsnu²) (both clipped at −1), the hot and dead pixel positions are fixed
 * patterns drawn once from `seed`; the temporal noise of frame f is drawn from (seed, f, pixel) by a counter-based
 * generator, so a frame is bit-identical for a given seed and frame index whatever the thread count.
 */
#ifndef FILTERCAM_SENSOR_MODEL_H
#define FILTERCAM_SENSOR_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/calib.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Parameters of the sensor model. Fill with fc_sensor_model_default() then change what you need. */
typedef struct fc_sensor_model {
    int32_t width, height;         /**< pixels (default 1456 × 1088, the Raspberry Pi Global Shutter camera) */
    double pitch_x_mm, pitch_y_mm; /**< pixel pitch (default 3.45 µm) */
    double wavelength_nm;          /**< photon energy h·c/λ (default 550 nm) */
    double quantum_efficiency;     /**< QE in (0, 1] (default 0.6) */
    double full_well_e;            /**< full-well capacity, electrons (default 10000) */
    double conversion_dn_per_e;    /**< K: DN per electron at unity gain (default 0.4, 4095 DN ≈ full well at 12 bit) */
    double read_noise_e;           /**< read noise σ, electrons rms (default 2.2) */
    double dark_current_e_s;       /**< dark current D, electrons per second (default 5) */
    double prnu;                   /**< relative σ of the pixel response (default 0.01) */
    double dsnu;                   /**< relative σ of the dark current (default 0.2) */
    double black_level_dn;         /**< offset added before quantisation (default 60) */
    int32_t adc_bits;              /**< 8..16 (default 12) */
    double gamma;                  /**< response exponent γ > 0 (default 1: linear) */
    double hot_fraction;           /**< fraction of hot pixels in [0, 1) (default 1e-5) */
    double hot_dark_e_s;           /**< dark current of a hot pixel, e⁻/s (default 2e4) */
    double dead_fraction;          /**< fraction of dead pixels in [0, 1) (default 1e-5) */
    uint64_t seed;                 /**< patterns and noise (default 1) */
    int32_t threads;               /**< worker threads 1..256 (default 1) */
} fc_sensor_model;

/** The defaults listed above. */
FC_API fc_result fc_sensor_model_default(fc_sensor_model *m);

/** FC_OK or FC_ERR_INVALID_ARGUMENT (with the offending field named in err, may be NULL). */
FC_API fc_result fc_sensor_model_validate(const fc_sensor_model *m, char *err, size_t errlen);

/** A sensor: the model and its fixed patterns. Immutable after creation (thread-safe to expose concurrently). */
typedef struct fc_sensor fc_sensor;

/** Validate the model and draw its fixed patterns. */
FC_API fc_result fc_sensor_create(const fc_sensor_model *m, fc_sensor **out, char *err, size_t errlen);
FC_API void fc_sensor_destroy(fc_sensor *s);

/** The model the sensor was created with. */
FC_API const fc_sensor_model *fc_sensor_get_model(const fc_sensor *s);

/** Expose the irradiance image (W/m², width·height, row-major; negative or non-finite values are invalid) for
 *  exposure_us at linear gain `gain` (> 0) as frame `frame_index`: raw DN into out[0 .. width·height). */
FC_API fc_result fc_sensor_expose(const fc_sensor *s, const double *irradiance, size_t len, double exposure_us,
                                  double gain, uint64_t frame_index, uint16_t *out, size_t out_len);

/** The fixed patterns, width·height each: 1 + PRNU_ij (0 at dead pixels), and the dark current D_ij (e⁻/s). */
FC_API const double *fc_sensor_response_map(const fc_sensor *s);
FC_API const double *fc_sensor_dark_map(const fc_sensor *s);

/** Pixel kinds of the defect map. */
enum { FC_PIXEL_OK = 0, FC_PIXEL_HOT = 1, FC_PIXEL_DEAD = 2 };
/** width·height bytes of FC_PIXEL_* (the truth a defective-pixel calibration should find). */
FC_API const uint8_t *fc_sensor_defect_map(const fc_sensor *s);

/** Photo-electrons per second of a unit-response pixel for 1 W/m² (QE·A·λ/(h·c)): converts the model's W/m² to
 *  the unit of a merged irradiance (calib.h, hdr.h). */
FC_API double fc_sensor_electrons_per_wm2(const fc_sensor_model *m);

/** The calibration that IS this sensor at linear gain `gain` (what a perfect calibration would measure; allocated
 *  like fc_calibration_init): g = K·gain, σ_R² = (g·σ_e)² + 1/12 (rounding), black level b, d_j = g·D_j,
 *  a_j = 1 + PRNU_j, hot and dead pixels as defects, saturation 4 σ_R below the full well. Needs a linear sensor
 *  (gamma 1: FC_ERR_UNSUPPORTED otherwise). */
FC_API fc_result fc_sensor_calibration(const fc_sensor *s, double gain, fc_calibration *cal);

#ifdef __cplusplus
}
#endif
#endif
