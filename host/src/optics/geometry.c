/* Validation and small helpers for the Setup-3 scan geometry.
 * SPDX-License-Identifier: MIT */
#include "filtercam/geometry.h"

#include <math.h>

static int positive(double v)
{
    return isfinite(v) && v > 0.0;
}

fc_result fc_geometry_validate(const fc_scan_geometry *g)
{
    if (!g) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!positive(g->h) || !positive(g->d) || !positive(g->pitch_x) || !positive(g->pitch_y)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!isfinite(g->x0) || !isfinite(g->y0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (g->nx < 1 || g->ny < 1 || g->width < 1 || g->height < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return FC_OK;
}

fc_result fc_geometry_pixel_centre(const fc_scan_geometry *g, double i, double j, double *s, double *t)
{
    if (!s || !t) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r != FC_OK) {
        return r;
    }
    if (!isfinite(i) || !isfinite(j)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *s = (i + 0.5 - 0.5 * (double)g->width) * g->pitch_x;
    *t = (j + 0.5 - 0.5 * (double)g->height) * g->pitch_y;
    return FC_OK;
}

fc_result fc_geometry_term(const fc_scan_geometry *g, double a, double b, double *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r != FC_OK) {
        return r;
    }
    if (!isfinite(a) || !isfinite(b)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double q = 1.0 + a * a + b * b;
    *out = 1.0 / (g->d * g->d * q * q);
    return FC_OK;
}
