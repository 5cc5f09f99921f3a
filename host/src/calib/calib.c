/* A camera calibration's maps: allocation, validation, and applying it to one raw frame.
 * SPDX-License-Identifier: MIT */
#include "filtercam/calib.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/big_alloc.h"
#include "errmsg.h"

fc_result fc_calibration_init(fc_calibration *cal, uint32_t width, uint32_t height, double black_level)
{
    if (!cal) {
        return FC_ERR_NULL_ARGUMENT;
    }
    memset(cal, 0, sizeof *cal);
    if (width == 0 || height == 0 || !isfinite(black_level)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const size_t n = (size_t)width * height;
    /* huge pages: the merge streams all four maps at once (common/big_alloc.h) */
    cal->black = big_alloc_zeroed(n * sizeof *cal->black);
    cal->dark_rate = big_alloc_zeroed(n * sizeof *cal->dark_rate);
    cal->flat = big_alloc_zeroed(n * sizeof *cal->flat);
    cal->defect = big_alloc_zeroed(n * sizeof *cal->defect);
    if (!cal->black || !cal->dark_rate || !cal->flat || !cal->defect) {
        fc_calibration_free(cal);
        return FC_ERR_NO_MEMORY;
    }
    for (size_t j = 0; j < n; ++j) {
        cal->black[j] = (float)black_level;
        cal->flat[j] = 1.0f;
    }
    cal->width = width;
    cal->height = height;
    cal->gain = 1.0;
    cal->read_noise = 0.0;
    cal->saturation = 65535.0;
    return FC_OK;
}

void fc_calibration_free(fc_calibration *cal)
{
    if (!cal) {
        return;
    }
    free(cal->black);
    free(cal->dark_rate);
    free(cal->flat);
    free(cal->defect);
    memset(cal, 0, sizeof *cal);
}

fc_result fc_calibration_check(const fc_calibration *cal, char *err, size_t errlen)
{
    if (!cal) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "no calibration given");
    }
    if (cal->width == 0 || cal->height == 0) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration has an empty size %ux%u", cal->width,
                       cal->height);
    }
    if (!cal->black || !cal->dark_rate || !cal->flat || !cal->defect) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "calibration is missing a map (black, dark, flat, defect)");
    }
    if (!(cal->gain > 0) || !isfinite(cal->gain)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration gain %g DN/e- must be positive", cal->gain);
    }
    if (!(cal->read_noise >= 0) || !isfinite(cal->read_noise)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration read noise %g DN must be >= 0",
                       cal->read_noise);
    }
    if (!(cal->saturation > 0) || !isfinite(cal->saturation)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration saturation %g DN must be positive",
                       cal->saturation);
    }
    return FC_OK;
}

fc_result fc_calibration_apply(const fc_calibration *cal, const uint16_t *raw, size_t raw_stride, double exposure_s,
                               float *out, size_t out_stride)
{
    if (!cal || !raw || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_calibration_check(cal, NULL, 0);
    if (r != FC_OK) {
        return r;
    }
    if (raw_stride < cal->width || out_stride < cal->width || !(exposure_s > 0) || !isfinite(exposure_s)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const float t = (float)exposure_s, g = (float)cal->gain, sat = (float)cal->saturation;
    for (uint32_t y = 0; y < cal->height; ++y) {
        const size_t row = (size_t)y * cal->width;
        const uint16_t *v = raw + (size_t)y * raw_stride;
        float *o = out + (size_t)y * out_stride;
        for (uint32_t x = 0; x < cal->width; ++x) {
            const size_t j = row + x;
            const float vf = (float)v[x];
            o[x] = (cal->defect[j] || vf >= sat)
                       ? NAN
                       : (vf - cal->black[j] - cal->dark_rate[j] * t) / (g * cal->flat[j] * t);
        }
    }
    return FC_OK;
}
