/* The calibration that IS a simulated sensor (filtercam/sensor_model.h): what a perfect calibration of it would
 * measure, for tests that check merged irradiance against the sensor's truth.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_COMMON_SENSOR_TRUTH_H
#define FILTERCAM_TESTS_COMMON_SENSOR_TRUTH_H

#include <math.h>
#include <stddef.h>

#include "check.h"
#include "filtercam/calib.h"
#include "filtercam/sensor_model.h"

/* Photo-electrons per second of a unit-response pixel for 1 W/m² (QE·A·λ/(h·c)). */
static inline double truth_electrons_per_wm2(const fc_sensor_model *m)
{
    const double planck = 6.62607015e-34, light_speed = 299792458.0;
    return m->quantum_efficiency * m->pitch_x_mm * m->pitch_y_mm * 1e-6 * m->wavelength_nm * 1e-9 /
           (planck * light_speed);
}

/* g = K·G, σ_R² = (g·σ_e)² + 1/12 (rounding), b, d_j = g·D_j, a_j = 1 + PRNU_j, the sensor's defects. */
static inline void truth_calibration(const fc_sensor *s, fc_calibration *cal)
{
    const fc_sensor_model *m = fc_sensor_get_model(s);
    const size_t n = (size_t)m->width * (size_t)m->height;
    EXPECT_OK(fc_calibration_init(cal, (uint32_t)m->width, (uint32_t)m->height, m->black_level_dn));
    cal->gain = m->conversion_dn_per_e;
    cal->read_noise = sqrt(pow(cal->gain * m->read_noise_e, 2) + 1.0 / 12.0);
    cal->saturation = m->black_level_dn + cal->gain * m->full_well_e - 4.0 * cal->read_noise;
    const double *resp = fc_sensor_response_map(s), *dark = fc_sensor_dark_map(s);
    const uint8_t *def = fc_sensor_defect_map(s);
    for (size_t j = 0; j < n; ++j) {
        cal->dark_rate[j] = (float)(cal->gain * dark[j]);
        cal->flat[j] = def[j] ? 1.0f : (float)resp[j];
        cal->defect[j] = def[j] ? (uint8_t)(def[j] == FC_PIXEL_HOT ? FC_DEFECT_HOT : FC_DEFECT_DEAD) : 0;
    }
}

#endif
