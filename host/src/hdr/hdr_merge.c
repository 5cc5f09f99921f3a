/* Inverse-variance merge of an exposure bracket (docs/hdr.md §2): rows handed out to threads, each row merged in
 * blocks of pixels by the kernel chosen for the CPU (hdr_merge_kernel.h): every frame read once per block, the
 * refinements on the block's samples in L1.
 * SPDX-License-Identifier: MIT */
#include "filtercam/hdr.h"

#include <math.h>
#include <stdlib.h>

#include "common/cpu_features.h"
#include "errmsg.h"
#include "hdr_merge_kernel.h"
#include "optics/parallel.h"

#define ROWS_PER_ITEM 8

void fc_hdr_options_default(fc_hdr_options *opt)
{
    if (!opt) {
        return;
    }
    *opt = (fc_hdr_options){.threads = 1, .refinements = 1, .saturation_sigmas = 3.0, .well_exposed_low = 0.02};
}

/* The kernel asked for; NULL when that is AVX2 or AVX-512 and this CPU or build has none. */
static hdr_block_fn block_kernel(fc_hdr_kernel which)
{
    /* the CPU's answers, asked once (benign race: every thread stores the same values) */
    static int avx2 = -1, avx512 = -1;
    if (__atomic_load_n(&avx2, __ATOMIC_RELAXED) < 0) {
        __atomic_store_n(&avx512, hdr_merge_block_avx512 != NULL && cpu_has_avx512vl(), __ATOMIC_RELAXED);
        __atomic_store_n(&avx2, hdr_merge_block_avx2 != NULL && cpu_has_avx2_fma(), __ATOMIC_RELAXED);
    }
    const int have2 = __atomic_load_n(&avx2, __ATOMIC_RELAXED), have512 = __atomic_load_n(&avx512, __ATOMIC_RELAXED);
    switch (which) {
    case FC_HDR_KERNEL_PORTABLE:
        return hdr_merge_block_portable;
    case FC_HDR_KERNEL_AVX2:
        return have2 ? hdr_merge_block_avx2 : NULL;
    case FC_HDR_KERNEL_AVX512:
        return have512 ? hdr_merge_block_avx512 : NULL;
    default:
        return have512 ? hdr_merge_block_avx512 : have2 ? hdr_merge_block_avx2 : hdr_merge_block_portable;
    }
}

static void merge_item(void *ctx, int64_t index, int32_t worker)
{
    const hdr_merge_job *job = ctx;
    const hdr_block_fn merge_block = job->kernel;
    fc_hdr_stats *st = &job->item_stats[index];
    *st = (fc_hdr_stats){0};
    const uint32_t y0 = (uint32_t)index * ROWS_PER_ITEM;
    const uint32_t y1 = y0 + ROWS_PER_ITEM < job->cal->height ? y0 + ROWS_PER_ITEM : job->cal->height;
    for (uint32_t y = y0; y < y1; ++y) {
        for (uint32_t x = 0; x < job->cal->width; x += HDR_BLOCK) {
            const uint32_t len = job->cal->width - x < HDR_BLOCK ? job->cal->width - x : HDR_BLOCK;
            merge_block(job, y, x, len, st);
        }
        st->pixels += job->cal->width;
    }
}

static fc_result check_inputs(const fc_calibration *cal, const fc_hdr_frame *frames, uint32_t n,
                              const fc_hdr_options *opt, size_t out_stride, char *err, size_t errlen)
{
    fc_result r = fc_calibration_check(cal, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    if (n == 0 || n > FC_HDR_MAX_FRAMES) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "%u frames given, a merge takes 1..%d", n,
                       FC_HDR_MAX_FRAMES);
    }
    if (out_stride < cal->width) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "output stride %zu is less than the width %u", out_stride,
                       cal->width);
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (!frames[i].data) {
            return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "frame %u has no data", i);
        }
        if (frames[i].stride < cal->width) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "frame %u: stride %zu is less than the width %u", i,
                           frames[i].stride, cal->width);
        }
        if (!(frames[i].exposure_s > 0) || !isfinite(frames[i].exposure_s)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "frame %u: exposure %g s must be positive", i,
                           frames[i].exposure_s);
        }
    }
    if (opt->kernel > FC_HDR_KERNEL_AVX512) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "unknown merge kernel %d", (int)opt->kernel);
    }
    if (!block_kernel(opt->kernel)) {
        return fc_fail(err, errlen, FC_ERR_UNSUPPORTED,
                       "the %s merge kernel needs an x86-64 CPU with %s and a build for x86-64; use the portable or "
                       "auto kernel",
                       opt->kernel == FC_HDR_KERNEL_AVX2 ? "AVX2/FMA" : "AVX-512VL",
                       opt->kernel == FC_HDR_KERNEL_AVX2 ? "AVX2 and FMA" : "AVX2, FMA, AVX-512F and AVX-512VL");
    }
    if (opt->threads < 1 || opt->threads > 256 || opt->refinements < 1 || opt->refinements > 8 ||
        !(opt->saturation_sigmas >= 0) || !(opt->background >= 0) ||
        !(opt->well_exposed_low > 0 && opt->well_exposed_low < 1)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "merge options out of range (threads 1..256, refinements 1..8, saturation_sigmas >= 0, "
                       "background >= 0, well_exposed_low in (0, 1))");
    }
    if (opt->response) {
        /* Every code must index the table: check the frames once rather than in the inner loop, by the largest code
         * of each row (a loop without a branch, which the compiler vectorises), and only in a row where that is out
         * of range for the pixel to name. */
        for (uint32_t i = 0; i < n; ++i) {
            for (uint32_t y = 0; y < cal->height; ++y) {
                const uint16_t *row = frames[i].data + (size_t)y * frames[i].stride;
                uint16_t top = 0;
                for (uint32_t x = 0; x < cal->width; ++x) {
                    top = row[x] > top ? row[x] : top;
                }
                for (uint32_t x = 0; top >= opt->response_size && x < cal->width; ++x) {
                    if (row[x] >= opt->response_size) {
                        return fc_fail(err, errlen, FC_ERR_FORMAT,
                                       "frame %u pixel (%u, %u): code %u is outside the response table (%u entries)", i,
                                       x, y, row[x], opt->response_size);
                    }
                }
            }
        }
    }
    return FC_OK;
}

fc_result fc_hdr_merge(const fc_calibration *cal, const fc_hdr_frame *frames, uint32_t n, const fc_hdr_options *opt,
                       float *irradiance, float *variance, size_t out_stride, fc_hdr_stats *stats, char *err,
                       size_t errlen)
{
    if (!cal || !frames || !irradiance) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "calibration, frames and irradiance are required");
    }
    fc_hdr_options defaults;
    fc_hdr_options_default(&defaults);
    if (!opt) {
        opt = &defaults;
    }
    fc_result r = check_inputs(cal, frames, n, opt, out_stride, err, errlen);
    if (r != FC_OK) {
        return r;
    }

    const int64_t items = (cal->height + ROWS_PER_ITEM - 1) / ROWS_PER_ITEM;
    fc_hdr_stats *item_stats = malloc((size_t)items * sizeof *item_stats);
    if (!item_stats) {
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for %lld row blocks", (long long)items);
    }
    hdr_merge_job job = {.cal = cal,
                         .frames = frames,
                         .n = n,
                         .opt = opt,
                         .irr = irradiance,
                         .var = variance,
                         .out_stride = out_stride,
                         .item_stats = item_stats,
                         .kernel = block_kernel(opt->kernel),
                         .g = (float)cal->gain,
                         .r2 = (float)(cal->read_noise * cal->read_noise) + 1e-6f,
                         .sat = (float)cal->saturation,
                         .k2 = (float)(opt->saturation_sigmas * opt->saturation_sigmas),
                         .low = (float)opt->well_exposed_low,
                         .background = (float)opt->background};
    for (uint32_t i = 0; i < n; ++i) {
        job.t[i] = (float)frames[i].exposure_s;
        job.r2_over_t[i] = job.r2 / job.t[i];
    }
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
    if (stats) {
        *stats = total;
    }
    return FC_OK;
}
