/* The HDR merge's SIMD block kernel, written once for the x86-64 kernels: hdr_merge_avx2.c and hdr_merge_avx512.c
 * each define the attribute SIMD (the target), the name SIMD_BLOCK, and the primitives that differ between AVX2's
 * masks in vector registers and AVX-512VL's mask registers, then include this file:
 *
 *   sample_mask unsaturated(code, sat)      which samples are below saturation
 *   __m256 where(ok, x)                      x where ok, else 0
 *   __m256 difference_where(ok, a, b)        a − b where ok, else 0
 *   __m256 min_where(ok, acc, x)             min(acc, x) where ok, else acc
 *   __m256 max_where(ok, acc, x)             max(acc, x) where ok, else acc
 *   void add_kept(t, t_keep, w, y, tt, num, den)   num += w·y and den += w·tt where t < t_keep
 *
 * The arithmetic is the portable kernel's, 8 pixels per instruction (docs/hdr.md §2.5). The pixels after the last
 * whole group of 8 go through the portable kernel, so each pixel's result depends only on its position.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_HDR_MERGE_SIMD_H
#define FILTERCAM_HDR_MERGE_SIMD_H

#include <immintrin.h>

#include "hdr_merge_kernel.h"

/* Pixels ahead of the loads that the pass over the frames prefetches (a prefetch never faults, so past the end of
 * a map is harmless): half a block, measured 3 % faster than two blocks at 12 MP. */
#define PREFETCH 128

/* 1/x, correctly rounded. A division, not the reciprocal estimate plus a Newton step: one operation for the vector
 * pipes, with the divider working beside them, where the estimate and its step are three (docs/hdr.md §2.5). */
SIMD static inline __m256 recip(__m256 x)
{
    return _mm256_div_ps(_mm256_set1_ps(1.0f), x);
}

/* s_max of hdr_clear_limit() for eight pixels' room = saturation − black: with u = room − s_max the positive root of
 * u² + k²g·u − k²(g·room + σ_R²) = 0, s_max = room + k²g/2 − √(k²g·k²g/4 + k²(g·room + σ_R²)); no room: −1. */
SIMD static inline __m256 clear_limit(__m256 room, const hdr_merge_job *job)
{
    const float half_kg = 0.5f * job->k2 * job->g;
    const __m256 disc =
        _mm256_fmadd_ps(_mm256_set1_ps(job->k2 * job->g), room, _mm256_set1_ps(half_kg * half_kg + job->k2 * job->r2));
    const __m256 root = _mm256_mul_ps(disc, _mm256_rsqrt_ps(disc)); /* a threshold: 12 bits are plenty */
    return _mm256_blendv_ps(_mm256_set1_ps(-1.0f), _mm256_sub_ps(_mm256_add_ps(room, _mm256_set1_ps(half_kg)), root),
                            _mm256_cmp_ps(room, _mm256_setzero_ps(), _CMP_GT_OQ));
}

/* Eight raw codes as 32-bit integers. */
SIMD static inline __m256i load_codes(const uint16_t *raw)
{
    return _mm256_cvtepu16_epi32(_mm_loadu_si128((const __m128i *)raw));
}

/* The frames of one block in ascending exposure: where each frame's row segment starts and its constants. */
typedef struct {
    const uint16_t *raw[FC_HDR_MAX_FRAMES];
    float t[FC_HDR_MAX_FRAMES], r2_over_t[FC_HDR_MAX_FRAMES];
} sorted_frames;

/* From a running estimate given by its sums, the next weights' g·rate (rate = g·a·Φ̂ + d = num/den + d, DN/s: it
 * only sets weights, so the 12-bit reciprocal serves; without samples 0·∞ makes it NaN, and max gives 0: such a pixel
 * has nothing to weigh) and the saturation rule's threshold on t: a sample is kept exactly when t < max(t_max, next
 * float after t_first), t_max = s_max/rate (§2.5). max returns its second operand where one is NaN: t_max is NaN for
 * s_max = 0 at rate 0, and then the shortest unsaturated sample is kept; the next float after t_first is NaN where
 * every sample is saturated, and nothing is. */
SIMD static inline void next_weights(__m256 num, __m256 den, __m256 dk, __m256 smax, __m256 after_first, __m256 g,
                                     float *grate, float *t_keep)
{
    const __m256 zero = _mm256_setzero_ps();
    const __m256 rate = _mm256_max_ps(_mm256_fmadd_ps(num, _mm256_rcp_ps(den), dk), zero);
    _mm256_store_ps(grate, _mm256_mul_ps(g, rate));
    _mm256_store_ps(t_keep, _mm256_max_ps(_mm256_mul_ps(smax, _mm256_rcp_ps(rate)), after_first)); /* rate 0: ±inf */
}

/* The block's nv pixels (a multiple of 8) in passes over the block, each a loop whose iterations (8 pixels) are
 * independent, so that the processor overlaps their chains of latency; the last refinement writes the outputs.
 * Inlined with n a constant for the common bracket sizes, so that the frame loops unroll. */
SIMD static inline __attribute__((always_inline)) void merge_groups(const hdr_merge_job *job, const sorted_frames *sf,
                                                                    const uint32_t n, uint32_t y, uint32_t x0,
                                                                    uint32_t nv, fc_hdr_stats *st)
{
    const fc_calibration *cal = job->cal;
    const size_t j0 = (size_t)y * cal->width + x0;
    const float *b = cal->black + j0, *d = cal->dark_rate + j0, *a = cal->flat + j0;
    const uint8_t *defect = cal->defect + j0;
    const float *lut = job->opt->response;
    const __m256 g = _mm256_set1_ps(job->g), sat = _mm256_set1_ps(job->sat), zero = _mm256_setzero_ps();
    const __m256 lowest = _mm256_set1_ps(-1e30f), inf = _mm256_set1_ps(__builtin_inff());
    const __m256 low = _mm256_set1_ps(job->low);
    _Alignas(32) float ym[FC_HDR_MAX_FRAMES][HDR_BLOCK]; /* v − b − d·t, 0 where saturated */
    _Alignas(32) float tm[FC_HDR_MAX_FRAMES][HDR_BLOCK]; /* t, 0 where saturated */
    _Alignas(32) float grate[HDR_BLOCK], t_keep[HDR_BLOCK], smax[HDR_BLOCK], after_first[HDR_BLOCK];
    _Alignas(32) float under[HDR_BLOCK]; /* a mask: the best sample is below the well-exposed range */

    const int more = job->opt->refinements > 1;
    /* Pass 0, one read of every frame: Σ y_i / (g·a·Σ t_i) over the unsaturated samples; the shortest unsaturated
     * exposure t_first; whether the best sample is well exposed. */
    for (uint32_t k = 0; k < nv; k += 8) {
        const __m256 bk = _mm256_loadu_ps(b + k), dk = _mm256_loadu_ps(d + k);
        __m256 n0 = zero, d0 = zero, hi = lowest, t_first = inf;
        if ((k & 15) == 0) { /* a cache line of floats ahead in each map: more streams than the prefetchers track */
            _mm_prefetch((const char *)(b + k + PREFETCH), _MM_HINT_T0);
            _mm_prefetch((const char *)(d + k + PREFETCH), _MM_HINT_T0);
            _mm_prefetch((const char *)(a + k + PREFETCH), _MM_HINT_T0);
        }
        for (uint32_t o = 0; o < n; ++o) {
            if ((k & 31) == 0) {
                _mm_prefetch((const char *)(sf->raw[o] + k + PREFETCH), _MM_HINT_T0);
            }
            const __m256i c = load_codes(sf->raw[o] + k);
            const __m256 code = _mm256_cvtepi32_ps(c);
            const __m256 v = lut ? _mm256_i32gather_ps(lut, c, 4) : code;
            const __m256 t = _mm256_set1_ps(sf->t[o]);
            const sample_mask ok = unsaturated(code, sat);
            const __m256 y_use = difference_where(ok, v, _mm256_fmadd_ps(dk, t, bk)), t_use = where(ok, t);
            _mm256_store_ps(ym[o] + k, y_use);
            _mm256_store_ps(tm[o] + k, t_use);
            n0 = _mm256_add_ps(n0, y_use);
            d0 = _mm256_add_ps(d0, t_use);
            t_first = min_where(ok, t_first, t);
            hi = max_where(ok, hi, y_use);
        }
        const __m256 room = _mm256_sub_ps(sat, bk);
        const __m256 smax_k = clear_limit(room, job);
        /* t ≤ t_first exactly when t < the next float after t_first. */
        const __m256 after_k =
            _mm256_castsi256_ps(_mm256_add_epi32(_mm256_castps_si256(t_first), _mm256_set1_epi32(1)));
        if (more) { /* what the refinements after the first need */
            _mm256_store_ps(smax + k, smax_k);
            _mm256_store_ps(after_first + k, after_k);
        }
        _mm256_store_ps(under + k, _mm256_cmp_ps(hi, _mm256_mul_ps(low, room), _CMP_LT_OQ));
        next_weights(n0, d0, dk, smax_k, after_k, g, grate + k, t_keep + k);
    }

    /* Refinements: Σ t·y/Var / (g·a·Σ t²/Var), frames in ascending exposure, with the weight t/Var = 1/(g·rate +
     * σ_R²/t) and a sample kept exactly when t < t_keep (next_weights). */
    float *irr = job->irr + (size_t)y * job->out_stride + x0;
    float *var = job->var ? job->var + (size_t)y * job->out_stride + x0 : NULL;
    const __m256 nan = _mm256_set1_ps(__builtin_nanf("")), background = _mm256_set1_ps(job->background);
    const int all_counted = job->background <= 0;
    uint32_t n_def = 0, n_sat = 0, n_under = 0;
    for (int32_t p = 0; p < job->opt->refinements; ++p) {
        const int last = p + 1 == job->opt->refinements;
        for (uint32_t k = 0; k < nv; k += 8) {
            const __m256 grate_k = _mm256_load_ps(grate + k), t_keep_k = _mm256_load_ps(t_keep + k);
            __m256 num = zero, den = zero;
            for (uint32_t o = 0; o < n; ++o) {
                add_kept(_mm256_set1_ps(sf->t[o]), t_keep_k,
                         recip(_mm256_add_ps(grate_k, _mm256_set1_ps(sf->r2_over_t[o]))), _mm256_load_ps(ym[o] + k),
                         _mm256_load_ps(tm[o] + k), &num, &den);
            }
            if (!last) {
                next_weights(num, den, _mm256_loadu_ps(d + k), _mm256_load_ps(smax + k),
                             _mm256_load_ps(after_first + k), g, grate + k, t_keep + k);
                continue;
            }
            /* Outputs and counts. One reciprocal gives both: q = 1/(g·a·Σ t²/Var), Φ̂ = num·q, Var Φ̂ = q²·Σ t²/Var
             * = 1/((g·a)²·Σ t²/Var). */
            const __m256i dm = _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)(defect + k)));
            const __m256 good = _mm256_castsi256_ps(_mm256_cmpeq_epi32(dm, _mm256_setzero_si256()));
            const __m256 den_pos = _mm256_cmp_ps(den, zero, _CMP_GT_OQ);
            const __m256 resolved = _mm256_and_ps(good, den_pos);
            const __m256 ga = _mm256_mul_ps(g, _mm256_loadu_ps(a + k));
            const __m256 q = recip(_mm256_mul_ps(ga, den)); /* NaN without samples: replaced below */
            const __m256 phi_k = _mm256_mul_ps(num, q);
            _mm256_storeu_ps(irr + k, _mm256_blendv_ps(nan, phi_k, resolved));
            if (var) {
                _mm256_storeu_ps(var + k, _mm256_blendv_ps(inf, _mm256_mul_ps(_mm256_mul_ps(q, q), den), resolved));
            }
            const __m256 counted = all_counted ? resolved : _mm256_cmp_ps(phi_k, background, _CMP_GE_OQ);
            const int m_good = _mm256_movemask_ps(good), m_res = _mm256_movemask_ps(resolved);
            const int m_under = _mm256_movemask_ps(_mm256_and_ps(counted, _mm256_load_ps(under + k)));
            n_def += 8u - (uint32_t)__builtin_popcount((unsigned)m_good);
            n_sat += (uint32_t)__builtin_popcount((unsigned)(m_good & ~m_res));
            n_under += (uint32_t)__builtin_popcount((unsigned)(m_res & m_under));
        }
    }
    st->defective += n_def;
    st->saturated += n_sat;
    st->underexposed += n_under;
}

SIMD static void SIMD_BLOCK(const hdr_merge_job *job, uint32_t y, uint32_t x0, uint32_t len, fc_hdr_stats *st)
{
    const uint32_t nv = len & ~7u;
    sorted_frames sf;
    for (uint32_t o = 0; o < job->n; ++o) {
        const uint32_t i = job->order[o];
        sf.raw[o] = job->frames[i].data + (size_t)y * job->frames[i].stride + x0;
        sf.t[o] = job->t[i];
        sf.r2_over_t[o] = job->r2_over_t[i];
    }
    switch (job->n) { /* brackets of up to 8 frames with the frame loops unrolled */
    case 1:
        merge_groups(job, &sf, 1, y, x0, nv, st);
        break;
    case 2:
        merge_groups(job, &sf, 2, y, x0, nv, st);
        break;
    case 3:
        merge_groups(job, &sf, 3, y, x0, nv, st);
        break;
    case 4:
        merge_groups(job, &sf, 4, y, x0, nv, st);
        break;
    case 5:
        merge_groups(job, &sf, 5, y, x0, nv, st);
        break;
    case 6:
        merge_groups(job, &sf, 6, y, x0, nv, st);
        break;
    case 7:
        merge_groups(job, &sf, 7, y, x0, nv, st);
        break;
    case 8:
        merge_groups(job, &sf, 8, y, x0, nv, st);
        break;
    default:
        merge_groups(job, &sf, job->n, y, x0, nv, st);
        break;
    }
    if (nv < len) {
        hdr_merge_block_portable(job, y, x0 + nv, len - nv, st);
    }
}

#endif
