/* Debevec–Malik response recovery (SIGGRAPH 1997; docs/hdr.md §4): the least-squares curve g(z) = ln f⁻¹(z) from
 * a static scene at several exposures, solved through its normal equations with the per-sample log irradiances
 * eliminated first (their block is diagonal), then the table raw code → linear DN for the merge.
 * SPDX-License-Identifier: MIT */
#include "filtercam/hdr.h"

#include <math.h>
#include <stdlib.h>

#include "errmsg.h"
#include "optics/linalg.h"

/* Largest curve solved (a dense levels × levels Cholesky): quantise deeper codes before recovery. */
#define RESPONSE_MAX_LEVELS 1024

/* Debevec's hat weight: trust mid-range codes, not those near the ends of the range. */
static double hat(uint32_t z, uint32_t levels)
{
    const double lo = (double)z, hi = (double)(levels - 1 - z);
    return lo < hi ? lo : hi;
}

fc_result fc_hdr_response_recover(const uint16_t *const *codes, const double *exposures, uint32_t n, uint32_t pixels,
                                  uint32_t levels, double lambda, double *curve, char *err, size_t errlen)
{
    if (!codes || !exposures || !curve) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "codes, exposures, curve");
    }
    if (n < 2 || pixels == 0 || levels < 4 || levels > RESPONSE_MAX_LEVELS || !(lambda >= 0)) {
        return fc_fail(
            err, errlen, FC_ERR_INVALID_ARGUMENT,
            "response recovery needs >= 2 frames, >= 1 sample, 4..%d levels, lambda >= 0 (got %u, %u, %u, %g)",
            RESPONSE_MAX_LEVELS, n, pixels, levels, lambda);
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (!codes[i]) {
            return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "frame %u has no codes", i);
        }
        if (!(exposures[i] > 0)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "exposure %u must be > 0", i);
        }
        for (uint32_t k = 0; k < pixels; ++k) {
            if (codes[i][k] >= levels) {
                return fc_fail(err, errlen, FC_ERR_FORMAT, "frame %u sample %u: code %u >= %u levels", i, k,
                               codes[i][k], levels);
            }
        }
    }
    const size_t L = levels;
    double *gm = calloc(L * L, sizeof *gm);
    double *rhs = calloc(L, sizeof *rhs);
    if (!gm || !rhs) {
        free(gm);
        free(rhs);
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for a %u-level response", levels);
    }
    /* Data rows w·(g(z_ki) − ln E_k) = w·ln t_i. For sample k: G[z][z] += w², C[z][k] = −w², E_k = Σ w²;
     * eliminating ln E_k subtracts (C E⁻¹ Cᵀ) from G and C E⁻¹ rhs_e from rhs_g. */
    for (uint32_t k = 0; k < pixels; ++k) {
        double e = 0, rhs_e = 0;
        for (uint32_t i = 0; i < n; ++i) {
            const double w = hat(codes[i][k], levels), w2 = w * w, lt = log(exposures[i]);
            gm[codes[i][k] * L + codes[i][k]] += w2;
            rhs[codes[i][k]] += w2 * lt;
            e += w2;
            rhs_e -= w2 * lt;
        }
        if (e == 0) {
            continue; /* every sample at the ends of the range: no information about E_k */
        }
        for (uint32_t i = 0; i < n; ++i) {
            const double wi = hat(codes[i][k], levels), wi2 = wi * wi;
            rhs[codes[i][k]] += wi2 * rhs_e / e;
            for (uint32_t m = 0; m < n; ++m) {
                const double wm = hat(codes[m][k], levels);
                gm[codes[i][k] * L + codes[m][k]] -= wi2 * wm * wm / e;
            }
        }
    }
    /* Smoothness rows λ·w(z)·(g(z−1) − 2g(z) + g(z+1)) = 0, and g(mid) = 0. */
    for (size_t z = 1; z + 1 < L; ++z) {
        const double s = lambda * hat((uint32_t)z, levels), s2 = s * s;
        const double c[3] = {1.0, -2.0, 1.0};
        for (int p = 0; p < 3; ++p) {
            for (int q = 0; q < 3; ++q) {
                gm[(z - 1 + (size_t)p) * L + (z - 1 + (size_t)q)] += s2 * c[p] * c[q];
            }
        }
    }
    gm[(L / 2) * L + L / 2] += 1.0;
    fc_result r = FC_OK;
    if (linalg_cholesky(gm, (int)L) != 0) {
        r = fc_fail(err, errlen, FC_ERR_NUMERICAL,
                    "the response is not determined: too few distinct codes or exposures (raise lambda or add frames)");
    } else {
        linalg_forward(gm, (int)L, rhs);
        linalg_backward_t(gm, (int)L, rhs);
        for (size_t z = 0; z < L; ++z) {
            curve[z] = rhs[z];
        }
    }
    free(gm);
    free(rhs);
    return r;
}

fc_result fc_hdr_response_table(const double *curve, uint32_t levels, uint32_t black, uint32_t white, float *table)
{
    if (!curve || !table) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (levels < 2 || black >= white || white >= levels) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double e0 = exp(curve[black]), e1 = exp(curve[white]);
    if (!(e1 > e0)) {
        return FC_ERR_NUMERICAL; /* the curve must increase between black and white */
    }
    for (uint32_t z = 0; z < levels; ++z) {
        table[z] = (float)(black + (double)(white - black) * (exp(curve[z]) - e0) / (e1 - e0));
    }
    return FC_OK;
}
