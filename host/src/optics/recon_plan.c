/* Per-axis reconstruction plans and the banded deconvolution of pixel averages (docs/bases.md §5).
 * SPDX-License-Identifier: MIT */
#include "optics/recon_plan.h"

#include <math.h>
#include <stdlib.h>

#include "optics/filter_internal.h"

/* Snap v to the nearest half-integer when within rounding distance, so that grid nodes and pixel boundaries
 * computed in floating point land exactly where they belong (weights of neighbours exactly 0, half-open boxes). */
static double snap_half(double v)
{
    const double r = round(2.0 * v) / 2.0;
    return fabs(v - r) < 1e-9 ? r : v;
}

void recon_axis_free(recon_axis *ax)
{
    free(ax->nterms);
    free(ax->missing);
    free(ax->terms);
    ax->nterms = NULL;
    ax->missing = NULL;
    ax->terms = NULL;
}

static int build_taps(recon_term *t, double v, const fc_filter1d *sensor)
{
    const int32_t tlo = (int32_t)floor(v - filter_end(sensor)) + 1, thi = (int32_t)floor(v - sensor->x0);
    t->ntaps = 0;
    for (int32_t k = tlo; k <= thi; ++k) {
        const double tw = fc_filter_eval(sensor, v - k);
        if (tw == 0.0) {
            continue;
        }
        if (t->ntaps == RECON_MAX_TAPS) {
            return -2;
        }
        t->tap_off[t->ntaps] = k;
        t->tap_w[t->ntaps++] = tw;
    }
    return 0;
}

int recon_axis_build(recon_axis *ax, int32_t npos, double out0, double step, double x0, double h, int32_t nheads,
                     double pitch, const fc_filter1d *phi, const fc_filter1d *sensor, int drop_missing)
{
    ax->npos = npos;
    ax->nterms = calloc((size_t)npos, sizeof *ax->nterms);
    ax->missing = calloc((size_t)npos, sizeof *ax->missing);
    ax->terms = calloc((size_t)npos * RECON_MAX_TERMS, sizeof *ax->terms);
    if (!ax->nterms || !ax->missing || !ax->terms) {
        recon_axis_free(ax);
        return -1;
    }
    for (int32_t p = 0; p < npos; ++p) {
        const double u = snap_half((out0 + (double)p * step - x0) / h);
        const int64_t mlo = (int64_t)floor(u - filter_end(phi)) + 1, mhi = (int64_t)floor(u - phi->x0);
        int32_t k = 0;
        for (int64_t m = mlo; m <= mhi; ++m) {
            const double w = fc_filter_eval(phi, u - (double)m);
            if (w == 0.0) {
                continue;
            }
            if (m < 0 || m >= nheads) {
                if (!drop_missing) {
                    ax->missing[p] = 1;
                }
                continue;
            }
            if (k == RECON_MAX_TERMS) {
                recon_axis_free(ax);
                return -2;
            }
            recon_term *t = &ax->terms[(size_t)p * RECON_MAX_TERMS + (size_t)k];
            t->head = (int32_t)m;
            t->w = w;
            if (build_taps(t, snap_half((u - (double)m) * h / pitch), sensor) != 0) {
                recon_axis_free(ax);
                return -2;
            }
            ++k;
        }
        ax->nterms[p] = k;
    }
    return 0;
}

void recon_band_free(recon_band *b)
{
    free(b->l);
    b->l = NULL;
}

int recon_band_factor(recon_band *b, const fc_filter1d *sensor, int32_t n)
{
    fc_filter1d box;
    (void)fc_bspline_filter(0, &box);
    const int32_t w = filter_overlap_reach(&box, sensor);
    double q[RECON_MAX_TAPS + 1];
    if (w > RECON_MAX_TAPS) {
        return -2;
    }
    for (int32_t t = 0; t <= w; ++t) {
        q[t] = filter_product_integral(&box, sensor, (double)t);
    }
    b->n = n;
    b->w = w;
    b->l = calloc((size_t)n * (size_t)(w + 1), sizeof *b->l);
    if (!b->l) {
        return -1;
    }
    const int32_t bw = w + 1;
    for (int32_t i = 0; i < n; ++i) {
        const int32_t k0 = i - w > 0 ? i - w : 0;
        for (int32_t k = k0; k <= i; ++k) {
            double s = q[i - k];
            for (int32_t p = k0; p < k; ++p) {
                s -= b->l[i * bw + (i - p)] * b->l[k * bw + (k - p)];
            }
            if (k < i) {
                b->l[i * bw + (i - k)] = s / b->l[k * bw];
            } else {
                if (!(s > 0.0)) {
                    recon_band_free(b);
                    return -2;
                }
                b->l[i * bw] = sqrt(s);
            }
        }
    }
    return 0;
}

void recon_band_solve(const recon_band *b, double *v)
{
    const int32_t n = b->n, w = b->w, bw = w + 1;
    for (int32_t i = 0; i < n; ++i) {
        double s = v[i];
        for (int32_t k = (i - w > 0 ? i - w : 0); k < i; ++k) {
            s -= b->l[i * bw + (i - k)] * v[k];
        }
        v[i] = s / b->l[i * bw];
    }
    for (int32_t i = n - 1; i >= 0; --i) {
        double s = v[i];
        for (int32_t k = i + 1; k <= (i + w < n - 1 ? i + w : n - 1); ++k) {
            s -= b->l[k * bw + (k - i)] * v[k];
        }
        v[i] = s / b->l[i * bw];
    }
}
