/* Piecewise-polynomial filters (fc_filter1d): evaluation, validation, support, knots and integral. A leaf of the
 * optics layer: the bases, the quadrature and the duals build on it.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "filtercam/basis.h"
#include "optics/filter_internal.h"

double fc_filter_eval(const fc_filter1d *f, double x)
{
    const double t = (x - f->x0) / f->step;
    if (!(t >= 0.0)) {
        return 0.0; /* also NaN */
    }
    const double fp = floor(t);
    if (fp >= (double)f->npieces) {
        return 0.0;
    }
    const double *c = f->coef[(int32_t)fp];
    const double u = t - fp;
    double v = c[f->degree];
    for (int k = f->degree - 1; k >= 0; --k) {
        v = v * u + c[k];
    }
    return v;
}

fc_result fc_filter_validate(const fc_filter1d *f)
{
    if (!f) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!isfinite(f->x0) || !isfinite(f->step) || !(f->step > 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (f->npieces < 1 || f->npieces > FC_FILTER_MAX_PIECES) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (f->degree < 0 || f->degree > FC_FILTER_MAX_DEGREE) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!isfinite(f->x0 + f->step * (double)f->npieces)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (int32_t p = 0; p < f->npieces; ++p) {
        for (int k = 0; k <= f->degree; ++k) {
            if (!isfinite(f->coef[p][k])) {
                return FC_ERR_INVALID_ARGUMENT;
            }
        }
    }
    return FC_OK;
}

fc_result fc_filter_eval_n(const fc_filter1d *f, const double *x, int64_t x_stride, size_t n, double *out,
                           int64_t out_stride)
{
    if (!f || (n && (!x || !out))) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (x_stride < 1 || out_stride < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result r = fc_filter_validate(f);
    if (r != FC_OK) {
        return r;
    }
    for (size_t i = 0; i < n; ++i) {
        out[(int64_t)i * out_stride] = fc_filter_eval(f, x[(int64_t)i * x_stride]);
    }
    return FC_OK;
}

fc_result fc_filter_support(const fc_filter1d *f, double *lo, double *hi)
{
    if (!lo || !hi) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_filter_validate(f);
    if (r != FC_OK) {
        return r;
    }
    *lo = f->x0;
    *hi = filter_end(f);
    return FC_OK;
}

fc_result fc_filter_breakpoints(const fc_filter1d *f, double *out, size_t cap, size_t *n)
{
    if (!n || (cap && !out)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_filter_validate(f);
    if (r != FC_OK) {
        return r;
    }
    *n = (size_t)f->npieces + 1;
    if (cap < *n) {
        return FC_ERR_CAPACITY;
    }
    for (int32_t p = 0; p <= f->npieces; ++p) {
        out[p] = filter_knot(f, p);
    }
    return FC_OK;
}

fc_result fc_filter_integral(const fc_filter1d *f, double *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_filter_validate(f);
    if (r != FC_OK) {
        return r;
    }
    double s = 0.0;
    for (int32_t p = 0; p < f->npieces; ++p) {
        for (int k = 0; k <= f->degree; ++k) {
            s += f->coef[p][k] / (double)(k + 1);
        }
    }
    *out = s * f->step;
    return FC_OK;
}
