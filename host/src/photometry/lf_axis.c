/* One axis of a sampled light field: its interpolation basis, locating and sampling.
 * SPDX-License-Identifier: MIT */
#include "photometry/lf_axis.h"

#include <math.h>

double lf_axis_extent_left(int32_t k)
{
    return k == 0 ? 0.5 : 1.0;
}

double lf_axis_extent_right(int32_t k, int32_t n)
{
    return k == n - 1 ? 0.5 : 1.0;
}

double lf_axis_phi(int32_t k, int32_t n, double u)
{
    if (u < 0.0) {
        if (u < -lf_axis_extent_left(k)) {
            return 0.0;
        }
        return k == 0 ? 1.0 : 1.0 + u;
    }
    if (u > lf_axis_extent_right(k, n)) {
        return 0.0;
    }
    return k == n - 1 ? 1.0 : 1.0 - u;
}

int lf_axis_locate(double c, double o, double s, int32_t n, int32_t *i0, double *t)
{
    const double f = (c - o) / s;
    if (!(f >= -0.5 && f <= (double)n - 0.5)) {
        return 0;
    }
    if (f <= 0.0) {
        *i0 = 0;
        *t = 0.0;
    } else if (f >= (double)(n - 1)) {
        *i0 = n - 1;
        *t = 0.0;
    } else {
        const double fl = floor(f);
        *i0 = (int32_t)fl;
        *t = f - fl;
    }
    return 1;
}

double lf_axis_sample(int32_t k, int32_t n, double r_side, double r)
{
    if (r_side < 0.5) { /* left half, mass ½: the flat outer half cell or the rising half hat */
        return k == 0 ? -0.5 * r : sqrt(r) - 1.0;
    }
    return k == n - 1 ? 0.5 * r : 1.0 - sqrt(r);
}
