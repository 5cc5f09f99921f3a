/* The HDR merge's portable block kernel (any CPU; also the tail of the AVX2 kernel's rows): the arithmetic of
 * docs/hdr.md §2 with exact divisions, masks instead of branches and restrict pointers, so that the compiler
 * vectorises the loops for the baseline instruction set. A leaf: hdr_merge.c and hdr_merge_avx2.c call it.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "hdr_merge_kernel.h"

static inline float max_f(float a, float b)
{
    return a > b ? a : b;
} /* finite values: no libm call */

/* s_max for a pixel with room = saturation − black: a predicted signal s keeps k σ of headroom, room − s >
 * k·sqrt(g·s + σ_R²), exactly when s < s_max (the left side falls with s). With u = room − s_max,
 * u² + k²g·u − k²(g·room + σ_R²) = 0; no room: never (−1, as s ≥ 0). docs/hdr.md §2. */
static inline float clear_limit(float room, const hdr_merge_job *job)
{
    const float kg = job->k2 * job->g;
    const float u = 0.5f * (sqrtf(kg * kg + 4.0f * job->k2 * (job->g * room + job->r2)) - kg);
    return room > 0 ? room - u : -1.0f; /* a select, so that the loop vectorises */
}

/* One frame's refinement step over the block (kept out of line so that its loop vectorises on its own): a sample
 * predicted within k σ of saturation (t ≥ t_max) is dropped unless its exposure is the pixel's shortest unsaturated
 * one (docs/hdr.md §2.4). */
__attribute__((noinline)) static void refine_frame(uint32_t len, float t, float r2_over_t, const float *restrict ym,
                                                   const float *restrict tm, const float *restrict grate,
                                                   const float *restrict tmax, const float *restrict t_first,
                                                   float *restrict num, float *restrict den)
{
    for (uint32_t k = 0; k < len; ++k) {
        const float keep = (float)((t < tmax[k]) | (t <= t_first[k]));
        const float w = keep / (grate[k] + r2_over_t); /* t/Var */
        num[k] += w * ym[k];
        den[k] += w * tm[k];
    }
}

void hdr_merge_block_portable(const hdr_merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st)
{
    const fc_calibration *cal = job->cal;
    const size_t j0 = (size_t)y * cal->width + x0;
    const float *b = cal->black + j0, *d = cal->dark_rate + j0, *a = cal->flat + j0;
    const uint8_t *defect = cal->defect + j0;
    const float g = job->g, sat = job->sat;
    const float *lut = job->opt->response;
    float ym[FC_HDR_MAX_FRAMES][HDR_BLOCK], tm[FC_HDR_MAX_FRAMES][HDR_BLOCK]; /* 0 where saturated */
    float ga[HDR_BLOCK], phi[HDR_BLOCK], num[HDR_BLOCK], den[HDR_BLOCK], best[HDR_BLOCK];
    float smax[HDR_BLOCK], grate[HDR_BLOCK], tmax[HDR_BLOCK], t_first[HDR_BLOCK];

    for (uint32_t k = 0; k < len; ++k) {
        ga[k] = g * a[k];
        smax[k] = clear_limit(sat - b[k], job);
        num[k] = den[k] = 0.0f;
        best[k] = -1e30f;
        t_first[k] = INFINITY;
    }
    /* Pass 0: Σ y_i / (g·a·Σ t_i) over the unsaturated samples — the Poisson ML estimate, unbiased, weights free
     * of the samples' noise; the shortest unsaturated exposure; the best unsaturated sample for the statistics. */
    for (uint32_t i = 0; i < job->n; ++i) {
        const uint16_t *raw = job->frames[i].data + (size_t)y * job->frames[i].stride + x0;
        const float t = job->t[i];
        for (uint32_t k = 0; k < len; ++k) {
            const float yk = (lut ? lut[raw[k]] : (float)raw[k]) - (b[k] + d[k] * t);
            const float ok = (float)raw[k] < sat ? 1.0f : 0.0f;
            ym[i][k] = ok * yk;
            tm[i][k] = ok * t;
            num[k] += ym[i][k];
            den[k] += tm[i][k];
            best[k] = max_f(best[k], ok * yk + (1.0f - ok) * -1e30f);
            t_first[k] = (float)raw[k] < sat && t < t_first[k] ? t : t_first[k];
        }
    }
    /* Division by a safe denominator, then the select: branch-free (a pixel without samples gets 0). */
    for (uint32_t k = 0; k < len; ++k) {
        const float q = num[k] / (ga[k] * (den[k] > 0 ? den[k] : 1.0f));
        phi[k] = den[k] > 0 ? q : 0.0f;
    }

    /* Refinements: Σ t·y/Var / (g·a·Σ t²/Var) over the frames in ascending exposure (refine_frame). */
    for (int32_t p = 0; p < job->opt->refinements; ++p) {
        for (uint32_t k = 0; k < len; ++k) {
            const float rate = max_f(ga[k] * phi[k] + d[k], 0.0f); /* DN/s */
            grate[k] = g * rate;
            tmax[k] = smax[k] / rate;
            num[k] = den[k] = 0.0f;
        }
        for (uint32_t o = 0; o < job->n; ++o) {
            const uint32_t i = job->order[o];
            refine_frame(len, job->t[i], job->r2_over_t[i], ym[i], tm[i], grate, tmax, t_first, num, den);
        }
        for (uint32_t k = 0; k < len; ++k) {
            const float q = num[k] / (ga[k] * (den[k] > 0 ? den[k] : 1.0f));
            phi[k] = den[k] > 0 ? q : 0.0f;
        }
    }

    float *irr = job->irr + (size_t)y * job->out_stride + x0;
    float *var = job->var ? job->var + (size_t)y * job->out_stride + x0 : NULL;
    for (uint32_t k = 0; k < len; ++k) {
        irr[k] = (defect[k] == 0) & (den[k] > 0) ? phi[k] : NAN;
    }
    if (var) {
        for (uint32_t k = 0; k < len; ++k) {
            const float v_out = 1.0f / (ga[k] * ga[k] * (den[k] > 0 ? den[k] : 1.0f));
            var[k] = (defect[k] == 0) & (den[k] > 0) ? v_out : INFINITY;
        }
    }
    /* Statistics as branch-free sums over the block (the loop vectorises), added once. */
    uint32_t n_def = 0, n_sat = 0, n_under = 0;
    for (uint32_t k = 0; k < len; ++k) {
        const uint32_t is_def = defect[k] != 0, resolved = (uint32_t)(is_def == 0) & (uint32_t)(den[k] > 0);
        const uint32_t counted = (job->background <= 0) | (phi[k] >= job->background);
        n_def += is_def;
        n_sat += (is_def == 0) & (resolved == 0);
        n_under += resolved & counted & (best[k] < job->low * (sat - b[k]));
    }
    st->defective += n_def;
    st->saturated += n_sat;
    st->underexposed += n_under; /* background 0 = none: a noise-level (even negative) estimate is underexposed */
}
