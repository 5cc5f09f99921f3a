/* The HDR merge's AVX2/FMA block kernel (hdr_merge_simd.h), with the masks as vector registers: a sample's mask is
 * set where it is saturated (the error budget is in docs/hdr.md §2.5).
 * SPDX-License-Identifier: MIT */
#include "hdr_merge_kernel.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define SIMD       __attribute__((target("avx2,fma")))
#define SIMD_BLOCK block_avx2

typedef __m256 sample_mask; /* all ones where the sample is saturated */

SIMD static inline sample_mask unsaturated(__m256 code, __m256 sat)
{
    return _mm256_cmp_ps(code, sat, _CMP_NLT_UQ);
}

SIMD static inline __m256 where(sample_mask clipped, __m256 x)
{
    return _mm256_andnot_ps(clipped, x);
}

SIMD static inline __m256 difference_where(sample_mask clipped, __m256 a, __m256 b)
{
    return _mm256_andnot_ps(clipped, _mm256_sub_ps(a, b));
}

SIMD static inline __m256 min_where(sample_mask clipped, __m256 acc, __m256 x)
{
    return _mm256_min_ps(_mm256_or_ps(clipped, x), acc); /* clipped: NaN, and min returns acc */
}

SIMD static inline __m256 max_where(sample_mask clipped, __m256 acc, __m256 x)
{
    return _mm256_max_ps(acc, _mm256_blendv_ps(x, _mm256_set1_ps(-1e30f), clipped));
}

SIMD static inline void add_kept(__m256 t, __m256 t_keep, __m256 w, __m256 y, __m256 tt, __m256 *num, __m256 *den)
{
    const __m256 w_kept = _mm256_and_ps(_mm256_cmp_ps(t, t_keep, _CMP_LT_OQ), w);
    *num = _mm256_fmadd_ps(w_kept, y, *num);
    *den = _mm256_fmadd_ps(w_kept, tt, *den);
}

#include "hdr_merge_simd.h"

const hdr_block_fn hdr_merge_block_avx2 = block_avx2;

#else
const hdr_block_fn hdr_merge_block_avx2 = 0;
#endif
