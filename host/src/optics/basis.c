/* The reconstruction bases as piecewise polynomials, their Gram sequences and exact product integration (filter.c
 * evaluates filters, quadrature.c integrates products of them).
 * SPDX-License-Identifier: MIT */
#include "filtercam/basis.h"

#include <math.h>
#include <string.h>

#include "optics/filter_internal.h"

static const char *const basis_names[FC_BASIS_COUNT_] = {"box", "hat", "bell", "bspline2", "bspline3"};

const char *fc_basis_name(fc_basis_kind kind)
{
    if ((int)kind < 0 || kind >= FC_BASIS_COUNT_) {
        return NULL;
    }
    return basis_names[kind];
}

fc_result fc_basis_from_name(const char *name, fc_basis_kind *kind)
{
    if (!name || !kind) {
        return FC_ERR_NULL_ARGUMENT;
    }
    for (int i = 0; i < (int)FC_BASIS_COUNT_; ++i) {
        if (strcmp(name, basis_names[i]) == 0) {
            *kind = (fc_basis_kind)i;
            return FC_OK;
        }
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_basis_is_interpolating(fc_basis_kind kind, int *interpolating)
{
    if (!interpolating) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if ((int)kind < 0 || kind >= FC_BASIS_COUNT_) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *interpolating = kind == FC_BASIS_BOX || kind == FC_BASIS_HAT || kind == FC_BASIS_BELL;
    return FC_OK;
}

static double binomial(int n, int k)
{
    double b = 1.0;
    for (int i = 1; i <= k; ++i) {
        b = b * (double)(n - k + i) / (double)i;
    }
    return b;
}

fc_result fc_bspline_filter(int32_t degree, fc_filter1d *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (degree < 0 || degree > FC_FILTER_MAX_DEGREE) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int r = degree;
    filter_clear(out);
    out->x0 = -0.5 * (double)(r + 1);
    out->step = 1.0;
    out->npieces = r + 1;
    out->degree = r;
    double fact = 1.0;
    for (int i = 2; i <= r; ++i) {
        fact *= (double)i;
    }
    /* β^r(x) = (1/r!) Σ_j (−1)^j C(r+1, j) (t − j)_+^r with t = x − x0; on piece p, t = u + p. */
    for (int p = 0; p <= r; ++p) {
        for (int j = 0; j <= p; ++j) {
            const double w = ((j & 1) ? -1.0 : 1.0) * binomial(r + 1, j) / fact;
            const double m = (double)(p - j);
            for (int k = 0; k <= r; ++k) {
                out->coef[p][k] += w * binomial(r, k) * pow(m, (double)(r - k));
            }
        }
    }
    return FC_OK;
}

static void bell_filter(fc_filter1d *out)
{
    static const double c[4][3] = {
        {0.0, 0.0, 0.5},  /* [−1, −½): 2(1 + x)², x = −1 + u/2 */
        {0.5, 1.0, -0.5}, /* [−½, 0):  1 − 2x²,   x = −½ + u/2 */
        {1.0, 0.0, -0.5}, /* [0, ½):   1 − 2x²,   x = u/2 */
        {0.5, -1.0, 0.5}, /* [½, 1):   2(1 − x)², x = ½ + u/2 */
    };
    filter_clear(out);
    out->x0 = -1.0;
    out->step = 0.5;
    out->npieces = 4;
    out->degree = 2;
    for (int p = 0; p < 4; ++p) {
        memcpy(out->coef[p], c[p], sizeof c[p]);
    }
}

fc_result fc_basis_filter(fc_basis_kind kind, fc_filter1d *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    switch (kind) {
    case FC_BASIS_BOX:
        return fc_bspline_filter(0, out);
    case FC_BASIS_HAT:
        return fc_bspline_filter(1, out);
    case FC_BASIS_BELL:
        bell_filter(out);
        return FC_OK;
    case FC_BASIS_BSPLINE2:
        return fc_bspline_filter(2, out);
    case FC_BASIS_BSPLINE3:
        return fc_bspline_filter(3, out);
    case FC_BASIS_COUNT_:
        break;
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_filter_integrate_product(const fc_filter1d *f, const fc_filter1d *g, double shift, double *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_filter_validate(f);
    if (r == FC_OK) {
        r = fc_filter_validate(g);
    }
    if (r != FC_OK) {
        return r;
    }
    if (!isfinite(shift)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = filter_product_integral(f, g, shift);
    return FC_OK;
}

fc_result fc_basis_gram(fc_basis_kind kind, double *out, size_t cap, size_t *n)
{
    if (!n || (cap && !out)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_filter1d phi;
    fc_result r = fc_basis_filter(kind, &phi);
    if (r != FC_OK) {
        return r;
    }
    const int32_t w = filter_overlap_reach(&phi, &phi);
    *n = (size_t)w + 1;
    if (cap < *n) {
        return FC_ERR_CAPACITY;
    }
    for (int32_t k = 0; k <= w; ++k) {
        out[k] = filter_product_integral(&phi, &phi, (double)k);
    }
    return FC_OK;
}
