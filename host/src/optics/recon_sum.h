/* Internal: the inner sum of the reconstruction's row kernel (docs/reconstruction.md §5), one output row at a time:
 * out[j] = f_j·Σ_t w_t·(g_t[j]·)c_t[j] over the source rows t that cover j, and the variance with w_t², g_t², f_j².
 * Two implementations with their own (fixed) rounding: the portable one (a·b + c, two roundings) and the AVX2/FMA
 * one (fused, one rounding), chosen once per call; each gives every element the same value whatever the chunking,
 * strides or alignment, so the whole-array and streaming calls, which share it, agree bit for bit.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_RECON_SUM_H
#define FILTERCAM_OPTICS_RECON_SUM_H

#include <stdint.h>

/** One source row of an output row, shifted: output element j reads c[j·cstride] (and v[j·vstride], g[j]). */
typedef struct recon_src {
    const float *c; /* coefficients */
    const float *v; /* their variance, or NULL (then for every source of the row) */
    const float *g; /* 1/G0 of the source pixels (approximate mode, box sensor basis; contiguous), or NULL */
    int64_t cstride, vstride;
    int64_t cdown, vdown; /* from c (v) to the same pixel one sensor row down (not used by the sum: for stepping
                             a run of rows) */
    float w, ww;          /* weight and its square */
    int32_t lo, hi;       /* the output elements it covers: [lo, hi) */
} recon_src;

/** Where one output row goes: o[j·os] (and ov[j·ovs] for the variance, or NULL); f: the factor f_j (1/G at the
 *  output's direction, exact mode) or NULL for 1. */
typedef struct recon_dst {
    float *o, *ov;
    int64_t os, ovs;
    const float *f;
} recon_dst;

/** Elements [jlo, jhi) of one output row from its n sources, in the order given. */
typedef void (*recon_sum_fn)(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, const recon_dst *dst);

void recon_sum_portable(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, const recon_dst *dst);

/** NULL where the compiler cannot build it (not x86-64 GCC/Clang); call only when cpu_has_avx2_fma(). */
extern const recon_sum_fn recon_sum_avx2;

/** [J0, J1) ⊆ [jlo, jhi): the elements every source covers with unit strides (the vector loop's range; empty when
 *  a stride is not 1). */
void recon_sum_common_range(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, int32_t *J0, int32_t *J1);

#endif
