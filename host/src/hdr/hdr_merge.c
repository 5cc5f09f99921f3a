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
} merge_job;

/* The linear value of a raw code (the response table maps the codes of non-linear cameras). */
static inline float sample_value(const merge_job *job, uint16_t code)
{
    return job->opt->response ? job->opt->response[code] : (float)code;
}

static void merge_block(const merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st)
{
    const fc_calibration *cal = job->cal;
    const size_t j0 = (size_t)y * cal->width + x0;
    const float *b = cal->black + j0, *d = cal->dark_rate + j0, *a = cal->flat + j0;
    const uint8_t *defect = cal->defect + j0;
    const float g = (float)cal->gain, r2 = (float)(cal->read_noise * cal->read_noise);
    const float sat = (float)cal->saturation;
    const float k2 = (float)(job->opt->saturation_sigmas * job->opt->saturation_sigmas);
    float ga[BLOCK], phi[BLOCK], num[BLOCK], den[BLOCK], nums[BLOCK], dens[BLOCK], best[BLOCK];

    for (uint32_t k = 0; k < len; ++k) {
        ga[k] = g * a[k];
        num[k] = den[k] = 0.0f;
    }
    /* Pass 0: Σ y_i / (g·a·Σ t_i) over the unsaturated samples — the Poisson ML estimate, unbiased, weights free
     * of the samples' noise. */
    for (uint32_t i = 0; i < job->n; ++i) {
        const uint16_t *raw = job->frames[i].data + (size_t)y * job->frames[i].stride + x0;
        const float t = (float)job->frames[i].exposure_s;
        for (uint32_t k = 0; k < len; ++k) {
            const float v = sample_value(job, raw[k]);
            const int ok = (float)raw[k] < sat;
            num[k] += ok ? v - b[k] - d[k] * t : 0.0f;
            den[k] += ok ? t : 0.0f;
        }
    }
    for (uint32_t k = 0; k < len; ++k) phi[k] = den[k] > 0 ? num[k] / (ga[k] * den[k]) : 0.0f;

    /* Refinements: weights t²/Var(v) at the running estimate; Σ t·y/Var / (g·a·Σ t²/Var). Samples predicted
     * within k σ of saturation are dropped unless nothing else remains (the "s" sums). */
    const int32_t passes = job->opt->refinements;
    for (int32_t p = 0; p < passes; ++p) {
        for (uint32_t k = 0; k < len; ++k) {
            num[k] = den[k] = nums[k] = dens[k] = 0.0f;
            best[k] = -INFINITY;
        }
        for (uint32_t i = 0; i < job->n; ++i) {
            const uint16_t *raw = job->frames[i].data + (size_t)y * job->frames[i].stride + x0;
            const float t = (float)job->frames[i].exposure_s;
            for (uint32_t k = 0; k < len; ++k) {
                const float v = sample_value(job, raw[k]);
                const int ok = (float)raw[k] < sat;
                const float yv = v - b[k] - d[k] * t;
                const float s = fmaxf(t * (ga[k] * phi[k] + d[k]), 0.0f); /* predicted signal, DN */
                const float var = g * s + r2 + 1e-6f;
                const float inv = 1.0f / var;
                const float head = sat - b[k] - s;
                const int safe = ok && head > 0 && head * head > k2 * var;
                num[k] += ok ? t * yv * inv : 0.0f;
                den[k] += ok ? t * t * inv : 0.0f;
                nums[k] += safe ? t * yv * inv : 0.0f;
                dens[k] += safe ? t * t * inv : 0.0f;
                best[k] = ok ? fmaxf(best[k], yv) : best[k];
            }
        }
        for (uint32_t k = 0; k < len; ++k) {
            const int use_safe = dens[k] > 0;
            const float nn = use_safe ? nums[k] : num[k], dd = use_safe ? dens[k] : den[k];
            den[k] = dd;
            phi[k] = dd > 0 ? nn / (ga[k] * dd) : 0.0f;
        }
    }

    float *irr = job->irr + (size_t)y * job->out_stride + x0;
    float *var = job->var ? job->var + (size_t)y * job->out_stride + x0 : NULL;
    const float low = (float)job->opt->well_exposed_low, background = (float)job->opt->background;
    for (uint32_t k = 0; k < len; ++k) {
        const int resolved = !defect[k] && den[k] > 0;
        const float v_out = 1.0f / (ga[k] * ga[k] * den[k]);
        irr[k] = resolved ? phi[k] : NAN;
        if (var) var[k] = resolved ? v_out : INFINITY;
        if (defect[k]) {
            st->defective++;
        } else if (!resolved) {
            st->saturated++;
        } else {
            /* background 0 = none: a noise-level estimate (even a negative one) is underexposed */
            if ((background <= 0 || phi[k] >= background) && best[k] < low * (sat - b[k])) st->underexposed++;
            if (phi[k] < st->irradiance_min) st->irradiance_min = phi[k];
            if (phi[k] > st->irradiance_max) st->irradiance_max = phi[k];
        }
    }
}

static void merge_item(void *ctx, int64_t index, int32_t worker)
{
    const merge_job *job = ctx;
    fc_hdr_stats *st = &job->item_stats[index];
    *st = (fc_hdr_stats){.irradiance_min = INFINITY, .irradiance_max = -INFINITY};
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
    (void)parallel_for(opt->threads, items, merge_item, &job);

    fc_hdr_stats total = {.irradiance_min = INFINITY, .irradiance_max = -INFINITY};
    for (int64_t i = 0; i < items; ++i) {
        total.pixels += item_stats[i].pixels;
        total.defective += item_stats[i].defective;
        total.saturated += item_stats[i].saturated;
        total.underexposed += item_stats[i].underexposed;
        total.irradiance_min = fmin(total.irradiance_min, item_stats[i].irradiance_min);
        total.irradiance_max = fmax(total.irradiance_max, item_stats[i].irradiance_max);
    }
    free(item_stats);
    if (stats) *stats = total;
    return FC_OK;
}
