/* The HDR merge's AVX-512VL block kernel (hdr_merge_simd.h): AVX2's 256-bit vectors with AVX-512's mask registers,
 * so that a saturated or dropped sample is left out by a masked operation instead of a blend or an and (the error
 * budget is in docs/hdr.md §2.5).
 * SPDX-License-Identifier: MIT */
#include "hdr_merge_kernel.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define SIMD       __attribute__((target("avx2,fma,avx512f,avx512vl")))
#define SIMD_BLOCK block_avx512

typedef __mmask8 sample_mask; /* set where the sample is below saturation */

SIMD static inline sample_mask unsaturated(__m256 code, __m256 sat)
{
    return _mm256_cmp_ps_mask(code, sat, _CMP_LT_OQ);
}

SIMD static inline __m256 where(sample_mask ok, __m256 x)
{
    return _mm256_maskz_mov_ps(ok, x);
}

SIMD static inline __m256 difference_where(sample_mask ok, __m256 a, __m256 b)
{
    return _mm256_maskz_sub_ps(ok, a, b);
}

SIMD static inline __m256 min_where(sample_mask ok, __m256 acc, __m256 x)
{
    return _mm256_mask_min_ps(acc, ok, acc, x);
}

SIMD static inline __m256 max_where(sample_mask ok, __m256 acc, __m256 x)
{
    return _mm256_mask_max_ps(acc, ok, acc, x);
}

SIMD static inline void add_kept(__m256 t, __m256 t_keep, __m256 w, __m256 y, __m256 tt, __m256 *num, __m256 *den)
{
    const __mmask8 kept = _mm256_cmp_ps_mask(t, t_keep, _CMP_LT_OQ);
    *num = _mm256_mask3_fmadd_ps(w, y, *num, kept);
    *den = _mm256_mask3_fmadd_ps(w, tt, *den, kept);
}

#include "hdr_merge_simd.h"

const hdr_block_fn hdr_merge_block_avx512 = block_avx512;

#else
const hdr_block_fn hdr_merge_block_avx512 = 0;
#endif
