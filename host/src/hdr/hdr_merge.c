/* Inverse-variance merge of an exposure bracket (docs/hdr.md §2): blocks of pixels, frames in the inner loop over
 * a block so that the compiler vectorises across pixels; rows handed out to threads.
 * SPDX-License-Identifier: MIT */
#include "filtercam/hdr.h"

#include <math.h>
#include <stdlib.h>

#include "errmsg.h"
#include "optics/parallel.h"

/* Pixels per block: the block's per-pixel state stays in L1 while every frame is read once per pass. */
#define BLOCK 256
#define ROWS_PER_ITEM 8

void fc_hdr_options_default(fc_hdr_options *opt)
{
    if (!opt) return;
    *opt = (fc_hdr_options){.threads = 1, .refinements = 1, .saturation_sigmas = 3.0, .well_exposed_low = 0.02};
}

typedef struct merge_job {
    const fc_calibration *cal;
    const fc_hdr_frame *frames;
    uint32_t n;
    const fc_hdr_options *opt;
    float *irr, *var;
    size_t out_stride;
    fc_hdr_stats *item_stats; /* one per item, reduced in order afterwards (deterministic) */
    uint32_t order[FC_HDR_MAX_FRAMES]; /* frames by ascending exposure (the refinement keeps the shortest) */
} merge_job;

static inline float max_f(float a, float b) { return a > b ? a : b; } /* finite values: no libm call */

/* One frame's row segment as linear values and 0/1 usability (below saturation): the arithmetic loops below then
 * run on plain float arrays, which the compiler vectorises. */
static inline __attribute__((always_inline)) void load_frame(const merge_job *job, uint32_t i, uint32_t y, uint32_t x0, uint32_t len, float *v, float *ok)
{
    const uint16_t *raw = job->frames[i].data + (size_t)y * job->frames[i].stride + x0;
    const float sat = (float)job->cal->saturation;
    const float *lut = job->opt->response;
    if (lut) {
        for (uint32_t k = 0; k < len; ++k) v[k] = lut[raw[k]];
    } else {
        for (uint32_t k = 0; k < len; ++k) v[k] = (float)raw[k];
    }
    for (uint32_t k = 0; k < len; ++k) ok[k] = (float)raw[k] < sat ? 1.0f : 0.0f;
}

/* x86-64: an AVX2 clone besides the baseline SSE2 one, chosen at load time (ifunc), so the portable binary uses
 * 8-wide vectors where the CPU has them. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define FC_MERGE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define FC_MERGE_CLONES
#endif

/* One frame's contribution to a refinement: weights t²/Var(v) at the running estimate; a sample predicted within
 * k σ of saturation is dropped unless no shorter sample was kept (den still 0). Arithmetic masks, not branches, and
 * restrict pointers, so that the loop vectorises. */
FC_MERGE_CLONES __attribute__((noinline)) static void refine_frame(
    uint32_t len, float t, const float *restrict v, const float *restrict ok, const float *restrict b,
    const float *restrict d, const float *restrict ga, const float *restrict phi, float g, float r2, float sat,
    float k2, float *restrict num, float *restrict den, float *restrict best)
{
    for (uint32_t k = 0; k < len; ++k) {
        const float yv = v[k] - b[k] - d[k] * t;
        const float s = max_f(t * (ga[k] * phi[k] + d[k]), 0.0f); /* predicted signal, DN */
        const float var = g * s + r2;
        const float head = sat - b[k] - s;
        const float keep = (float)(((head > 0) & (head * head > k2 * var)) | (den[k] == 0));
        const float w = keep * ok[k] / var;
        num[k] += t * yv * w;
        den[k] += t * t * w;
        best[k] = max_f(best[k], ok[k] * yv + (1.0f - ok[k]) * -1e30f);
    }
}

FC_MERGE_CLONES static void merge_block(const merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st)
{
    const fc_calibration *cal = job->cal;
    const size_t j0 = (size_t)y * cal->width + x0;
    const float *b = cal->black + j0, *d = cal->dark_rate + j0, *a = cal->flat + j0;
    const uint8_t *defect = cal->defect + j0;
    const float g = (float)cal->gain, r2 = (float)(cal->read_noise * cal->read_noise) + 1e-6f;
    const float sat = (float)cal->saturation;
    const float k2 = (float)(job->opt->saturation_sigmas * job->opt->saturation_sigmas);
    float val[FC_HDR_MAX_FRAMES][BLOCK], use[FC_HDR_MAX_FRAMES][BLOCK];
    float ga[BLOCK], phi[BLOCK], num[BLOCK], den[BLOCK], best[BLOCK];

    for (uint32_t k = 0; k < len; ++k) {
        ga[k] = g * a[k];
        num[k] = den[k] = 0.0f;
    }
    /* Pass 0: Σ y_i / (g·a·Σ t_i) over the unsaturated samples — the Poisson ML estimate, unbiased, weights free
     * of the samples' noise. */
    for (uint32_t i = 0; i < job->n; ++i) {
        float *v = val[i], *ok = use[i];
        load_frame(job, i, y, x0, len, v, ok);
        const float t = (float)job->frames[i].exposure_s;
        for (uint32_t k = 0; k < len; ++k) {
            num[k] += ok[k] * (v[k] - b[k] - d[k] * t);
            den[k] += ok[k] * t;
        }
    }
    /* Division by a safe denominator, then the select: branch-free (a pixel without samples gets 0). */
    for (uint32_t k = 0; k < len; ++k) {
        const float q = num[k] / (ga[k] * (den[k] > 0 ? den[k] : 1.0f));
        phi[k] = den[k] > 0 ? q : 0.0f;
    }

    /* Refinements: Σ t·y/Var / (g·a·Σ t²/Var) over the frames in ascending exposure (refine_frame). */
    const int32_t passes = job->opt->refinements;
    for (int32_t p = 0; p < passes; ++p) {
        for (uint32_t k = 0; k < len; ++k) {
            num[k] = den[k] = 0.0f;
            best[k] = -1e30f;
        }
        for (uint32_t o = 0; o < job->n; ++o) {
            const uint32_t i = job->order[o];
            refine_frame(len, (float)job->frames[i].exposure_s, val[i], use[i], b, d, ga, phi, g, r2, sat, k2, num, den,
                         best);
        }
        for (uint32_t k = 0; k < len; ++k) {
            const float q = num[k] / (ga[k] * (den[k] > 0 ? den[k] : 1.0f));
            phi[k] = den[k] > 0 ? q : 0.0f;
        }
    }

    float *irr = job->irr + (size_t)y * job->out_stride + x0;
    float *var = job->var ? job->var + (size_t)y * job->out_stride + x0 : NULL;
    const float low = (float)job->opt->well_exposed_low, background = (float)job->opt->background;
    for (uint32_t k = 0; k < len; ++k) irr[k] = (defect[k] == 0) & (den[k] > 0) ? phi[k] : NAN;
    if (var)
        for (uint32_t k = 0; k < len; ++k) {
            const float v_out = 1.0f / (ga[k] * ga[k] * (den[k] > 0 ? den[k] : 1.0f));
            var[k] = (defect[k] == 0) & (den[k] > 0) ? v_out : INFINITY;
        }
    /* Statistics as branch-free sums over the block (the loop vectorises), added once. */
    uint32_t n_def = 0, n_sat = 0, n_under = 0;
    for (uint32_t k = 0; k < len; ++k) {
        const uint32_t is_def = defect[k] != 0, resolved = (uint32_t)(is_def == 0) & (uint32_t)(den[k] > 0);
        const uint32_t counted = (background <= 0) | (phi[k] >= background);
        n_def += is_def;
        n_sat += (is_def == 0) & (resolved == 0);
        n_under += resolved & counted & (best[k] < low * (sat - b[k]));
    }
    st->defective += n_def;
    st->saturated += n_sat;
    st->underexposed += n_under; /* background 0 = none: a noise-level (even negative) estimate is underexposed */
}

static void merge_item(void *ctx, int64_t index, int32_t worker)
{
    const merge_job *job = ctx;
    fc_hdr_stats *st = &job->item_stats[index];
    *st = (fc_hdr_stats){0};
    const uint32_t y0 = (uint32_t)index * ROWS_PER_ITEM;
    const uint32_t y1 = y0 + ROWS_PER_ITEM < job->cal->height ? y0 + ROWS_PER_ITEM : job->cal->height;
    for (uint32_t y = y0; y < y1; ++y) {
        for (uint32_t x = 0; x < job->cal->width; x += BLOCK) {
            const uint32_t len = job->cal->width - x < BLOCK ? job->cal->width - x : BLOCK;
            merge_block(job, y, x, len, st);
        }
        st->pixels += job->cal->width;
    }
}

static fc_result check_inputs(const fc_calibration *cal, const fc_hdr_frame *frames, uint32_t n,
                              const fc_hdr_options *opt, size_t out_stride, char *err, size_t errlen)
{
    fc_result r = fc_calibration_check(cal, err, errlen);
    if (r != FC_OK) return r;
    if (n == 0 || n > FC_HDR_MAX_FRAMES)
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "%u frames given, a merge takes 1..%d", n,
                       FC_HDR_MAX_FRAMES);
    if (out_stride < cal->width)
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "output stride %zu is less than the width %u",
                       out_stride, cal->width);
    for (uint32_t i = 0; i < n; ++i) {
        if (!frames[i].data) return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "frame %u has no data", i);
        if (frames[i].stride < cal->width)
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "frame %u: stride %zu is less than the width %u", i,
                           frames[i].stride, cal->width);
        if (!(frames[i].exposure_s > 0) || !isfinite(frames[i].exposure_s))
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "frame %u: exposure %g s must be positive", i,
                           frames[i].exposure_s);
    }
    if (opt->threads < 1 || opt->threads > 256 || opt->refinements < 1 || opt->refinements > 8 ||
        !(opt->saturation_sigmas >= 0) || !(opt->background >= 0) ||
        !(opt->well_exposed_low > 0 && opt->well_exposed_low < 1))
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "merge options out of range (threads 1..256, refinements 1..8, saturation_sigmas >= 0, "
                       "background >= 0, well_exposed_low in (0, 1))");
    if (opt->response) {
        /* Every code must index the table: check the frames once rather than in the inner loop. */
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t y = 0; y < cal->height; ++y)
                for (uint32_t x = 0; x < cal->width; ++x)
                    if (frames[i].data[(size_t)y * frames[i].stride + x] >= opt->response_size)
                        return fc_fail(err, errlen, FC_ERR_FORMAT,
                                       "frame %u pixel (%u, %u): code %u is outside the response table (%u entries)",
                                       i, x, y, frames[i].data[(size_t)y * frames[i].stride + x], opt->response_size);
    }
    return FC_OK;
}

fc_result fc_hdr_merge(const fc_calibration *cal, const fc_hdr_frame *frames, uint32_t n, const fc_hdr_options *opt,
                       float *irradiance, float *variance, size_t out_stride, fc_hdr_stats *stats, char *err,
                       size_t errlen)
{
    if (!cal || !frames || !irradiance)
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "calibration, frames and irradiance are required");
    fc_hdr_options defaults;
    fc_hdr_options_default(&defaults);
    if (!opt) opt = &defaults;
    fc_result r = check_inputs(cal, frames, n, opt, out_stride, err, errlen);
    if (r != FC_OK) return r;

    const int64_t items = (cal->height + ROWS_PER_ITEM - 1) / ROWS_PER_ITEM;
    fc_hdr_stats *item_stats = malloc((size_t)items * sizeof *item_stats);
    if (!item_stats) return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for %lld row blocks", (long long)items);
    merge_job job = {.cal = cal, .frames = frames, .n = n, .opt = opt, .irr = irradiance, .var = variance,
                     .out_stride = out_stride, .item_stats = item_stats};
    for (uint32_t i = 0; i < n; ++i) { /* insertion sort by exposure: n ≤ 32 */
        uint32_t k = i;
        while (k > 0 && frames[job.order[k - 1]].exposure_s > frames[i].exposure_s) {
            job.order[k] = job.order[k - 1];
            k--;
        }
        job.order[k] = i;
    }
    (void)parallel_for(opt->threads, items, merge_item, &job);

    fc_hdr_stats total = {0};
    for (int64_t i = 0; i < items; ++i) {
        total.pixels += item_stats[i].pixels;
        total.defective += item_stats[i].defective;
        total.saturated += item_stats[i].saturated;
        total.underexposed += item_stats[i].underexposed;
    }
    free(item_stats);
    if (stats) *stats = total;
    return FC_OK;
}
