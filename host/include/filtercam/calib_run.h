/* Calibrating a camera: the capture sequence (dark frames with the light off, flat frames and an overexposed frame
 * with it on) through the camera API, and the fits of calib.h on the frames. docs/hdr.md §5.
 * SPDX-License-Identifier: MIT
 */
#ifndef FILTERCAM_CALIB_RUN_H
#define FILTERCAM_CALIB_RUN_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/calib.h"
#include "filtercam/camera.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

struct fc_gantry;

/** Switch the light source on (1) or off (0). fc_gpio_light (gpio.h: the relay, behind the interlock) and
 *  fc_aux_light_set (the controller's auxiliary output) have this form. */
typedef fc_result (*fc_light_fn)(void *user, int on);

/** The controller's auxiliary outputs as a light switch: user is an fc_aux_light. */
typedef struct fc_aux_light {
    struct fc_gantry *gantry;
    uint8_t mask; /**< the output bits that power the light */
} fc_aux_light;
FC_API fc_result fc_aux_light_set(void *user, int on);

/** What to capture. The flat frames need a uniform, stable source filling the sensor (a diffuser or an
 *  integrating sphere): the flat field holds everything that is not uniform. */
typedef struct fc_calib_plan {
    const double *dark_exposures_s; /**< ≥ 2 distinct exposures (the shortest also gives the read noise) */
    uint32_t dark_count;
    uint32_t dark_frames;           /**< frames per dark exposure, ≥ 2 (8 or more classify noisy pixels) */
    const double *flat_exposures_s; /**< ≥ 1 levels below saturation (several: photon transfer and linearity) */
    uint32_t flat_count;
    uint32_t flat_frames;        /**< frames per flat level, ≥ 2 */
    double overexposed_s;        /**< exposure that saturates every pixel (the saturation level) */
    double gain;                 /**< analogue gain of every frame (the calibration holds for this gain) */
    double hot_sigmas;           /**< hot-pixel threshold in robust σ (e.g. 8) */
    double dead_tolerance;       /**< dead-pixel threshold on |a − 1| (e.g. 0.5) */
    double saturation_margin_dn; /**< below the lowest clip level (e.g. 4 read-noise σ) */
    int32_t timeout_ms;          /**< per frame */
    /** Called after every frame (may be NULL) with the frames done and the total; a result other than FC_OK
     *  (e.g. FC_ERR_INTERRUPTED for Ctrl-C) stops the sequence with that result, the light off. */
    fc_result (*progress)(void *user, uint32_t done, uint32_t total);
    void *progress_user;
} fc_calib_plan;

/** Capture the plan with the camera (configured, stopped; exposure and gain are set here, the applied values read
 *  back from each frame's metadata) and fit *out (allocated; free with fc_calibration_free) and *lin (may be
 *  NULL). The light is switched off for the darks and on for the flats, and is off again when this returns, also
 *  on failure. Camera, light and fit errors are returned with a message naming the step. */
FC_API fc_result fc_calibrate_camera(fc_camera *cam, const fc_calib_plan *plan, fc_light_fn light, void *light_user,
                                     fc_calibration *out, fc_linearity *lin, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
