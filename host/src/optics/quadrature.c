/* Gauss–Legendre rules and exact integration of products of piecewise polynomials; derivatives of filters.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "filtercam/basis.h"
#include "optics/filter_internal.h"

fc_result fc_gauss_legendre(int32_t n, double *nodes, double *weights)
{
    if (!nodes || !weights) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (n < 1 || n > 64) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double pi = 3.14159265358979323846;
    for (int32_t i = 0; i < (n + 1) / 2; ++i) {
        double z = cos(pi * ((double)i + 0.75) / ((double)n + 0.5));
        double dp = 1.0;
        for (int it = 0; it < 100; ++it) {
            double p1 = 1.0, p2 = 0.0;
            for (int32_t j = 1; j <= n; ++j) {
                const double p3 = p2;
                p2 = p1;
                p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / (double)j;
            }
            dp = (double)n * (z * p1 - p2) / (z * z - 1.0);
            const double dz = p1 / dp;
            z -= dz;
            if (fabs(dz) < 1e-16) {
                break;
            }
        }
        nodes[i] = -z;
        nodes[n - 1 - i] = z;
        weights[i] = weights[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    return FC_OK;
}

/* The first knot of f strictly greater than x (or +inf beyond the support). */
static double next_knot(const fc_filter1d *f, double offset, double x)
{
    double p = floor((x - offset - f->x0) / f->step) + 1.0;
    if (p < 0.0) {
        p = 0.0;
    }
    double k = offset + f->x0 + p * f->step;
    if (k <= x) {
        k = offset + f->x0 + (p + 1.0) * f->step;
    }
    return k;
}

double filter_product_integral(const fc_filter1d *f, const fc_filter1d *g, double shift)
{
    const double lo = fmax(f->x0, g->x0 + shift);
    const double hi = fmin(filter_end(f), filter_end(g) + shift);
    if (!(hi > lo)) {
        return 0.0;
    }
    double xg[8], wg[8];
    const int32_t n = (f->degree + g->degree) / 2 + 1; /* exact for degree 2n − 1 ≥ deg f + deg g */
    (void)fc_gauss_legendre(n, xg, wg);
    double sum = 0.0, cur = lo;
    const int32_t max_iter = f->npieces + g->npieces + 4;
    for (int32_t it = 0; it < max_iter && cur < hi; ++it) {
        double nxt = fmin(next_knot(f, 0.0, cur), next_knot(g, shift, cur));
        if (nxt > hi) {
            nxt = hi;
        }
        const double c = 0.5 * (cur + nxt), r = 0.5 * (nxt - cur);
        double part = 0.0;
        for (int32_t i = 0; i < n; ++i) {
            const double x = c + r * xg[i];
            part += wg[i] * fc_filter_eval(f, x) * fc_filter_eval(g, x - shift);
        }
        sum += part * r;
        cur = nxt;
    }
    return sum;
}

int32_t filter_overlap_reach(const fc_filter1d *f, const fc_filter1d *g)
{
    /* overlap of [f.lo, f.hi) and [g.lo + w, g.hi + w) has positive length iff w < f.hi − g.lo */
    const double reach = filter_end(f) - g->x0;
    int32_t w = (int32_t)ceil(reach) - 1;
    return w < 0 ? 0 : w;
}

void filter_derivative(const fc_filter1d *f, int m, fc_filter1d *out)
{
    *out = *f;
    for (int order = 0; order < m; ++order) {
        const int deg = out->degree;
        for (int32_t p = 0; p < out->npieces; ++p) {
            for (int k = 0; k < deg; ++k) {
                out->coef[p][k] = (double)(k + 1) * out->coef[p][k + 1] / out->step;
            }
            out->coef[p][deg] = 0.0;
        }
        out->degree = deg > 0 ? deg - 1 : 0;
    }
}
