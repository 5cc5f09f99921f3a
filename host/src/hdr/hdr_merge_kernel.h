/* The HDR merge's per-block kernels (docs/hdr.md §2, "Speed"): the portable one and the AVX2/FMA one, chosen
 * at run time by hdr_merge.c. Both compute, for one row segment of at most HDR_BLOCK pixels, pass 0 (the Poisson
 * ML estimate), the refinements at the running estimate, the outputs and the statistics.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_HDR_MERGE_KERNEL_H
#define FILTERCAM_HDR_MERGE_KERNEL_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/hdr.h"

/* Pixels per block: the block's per-frame samples (2 floats each) and per-pixel state stay in L1 while every frame
 * is read from memory once. */
#define HDR_BLOCK 256

typedef struct hdr_merge_job hdr_merge_job;

/* Merge pixels x0 .. x0+len−1 of row y (len ≤ HDR_BLOCK) into the outputs and add the block's counts to *st. */
typedef void (*hdr_block_fn)(const hdr_merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st);

struct hdr_merge_job {
    const fc_calibration *cal;
    const fc_hdr_frame *frames;
    uint32_t n;
    const fc_hdr_options *opt;
    float *irr, *var;
    size_t out_stride;
    fc_hdr_stats *item_stats;           /* one per item, reduced in order afterwards (deterministic) */
    uint32_t order[FC_HDR_MAX_FRAMES];  /* frames by ascending exposure (the refinement keeps the shortest) */
    float t[FC_HDR_MAX_FRAMES];         /* exposure of frame i, s */
    float r2_over_t[FC_HDR_MAX_FRAMES]; /* σ_R²/t_i: Var/t = g·rate + σ_R²/t */
    /* Per-merge constants of the noise model and the thresholds. */
    float g, r2, sat, k2, low, background;
    hdr_block_fn kernel; /* the block kernel for this CPU */
};

void hdr_merge_block_portable(const hdr_merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st);

/* NULL where the compiler cannot build it (not x86-64 GCC/Clang). Call only when cpu_has_avx2_fma(). */
extern const hdr_block_fn hdr_merge_block_avx2;

/* The same with AVX-512VL's mask registers; NULL likewise. Call only when cpu_has_avx512vl(). */
extern const hdr_block_fn hdr_merge_block_avx512;

#endif
