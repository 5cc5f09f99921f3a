/* The reconstruction's inner sum with AVX2/FMA (recon_sum.h): 32 output elements at a time in registers across
 * all sources (four independent chains hide the FMA latency), acc = fma(w, x, acc) with one rounding; the edges,
 * the rest of a row and strided data element by element with the same fused operation, so every element gets the
 * same value however the row is cut. (Streaming stores for large outputs were tried: no gain measured.)
 * SPDX-License-Identifier: MIT */
#include "optics/recon_sum.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define AVX2 __attribute__((target("avx2,fma")))

#define RECON_TARGET AVX2
#define RECON_MADD   __builtin_fmaf
#include "optics/recon_sum_one.h"

/* Elements [j, j + 8·K) (K ≤ 4), every source covering them with unit strides; outputs contiguous. */
AVX2 __attribute__((always_inline)) static inline void sum_vec(const recon_src *src, int32_t n, int32_t j, int K,
                                                               const recon_dst *dst)
{
    __m256 acc[4], accv[4];
#pragma GCC unroll 4
    for (int k = 0; k < 4; ++k) {
        acc[k] = accv[k] = _mm256_setzero_ps();
    }
    for (int32_t t = 0; t < n; ++t) {
        const recon_src *s = &src[t];
        const __m256 w = _mm256_set1_ps(s->w);
        const float *c = s->c + j, *g = s->g ? s->g + j : 0;
#pragma GCC unroll 4
        for (int k = 0; k < K; ++k) {
            const __m256 ck = _mm256_loadu_ps(c + 8 * k);
            acc[k] = _mm256_fmadd_ps(w, g ? _mm256_mul_ps(_mm256_loadu_ps(g + 8 * k), ck) : ck, acc[k]);
        }
        if (dst->ov) {
            const __m256 ww = _mm256_set1_ps(s->ww);
            const float *v = s->v + j;
#pragma GCC unroll 4
            for (int k = 0; k < K; ++k) {
                __m256 vk = _mm256_loadu_ps(v + 8 * k);
                if (g) {
                    const __m256 gk = _mm256_loadu_ps(g + 8 * k);
                    vk = _mm256_mul_ps(gk, _mm256_mul_ps(gk, vk));
                }
                accv[k] = _mm256_fmadd_ps(ww, vk, accv[k]);
            }
        }
    }
#pragma GCC unroll 4
    for (int k = 0; k < K; ++k) {
        const __m256 f = dst->f ? _mm256_loadu_ps(dst->f + j + 8 * k) : _mm256_set1_ps(1.0f);
        _mm256_storeu_ps(dst->o + j + 8 * k, dst->f ? _mm256_mul_ps(f, acc[k]) : acc[k]);
        if (dst->ov) {
            _mm256_storeu_ps(dst->ov + j + 8 * k, dst->f ? _mm256_mul_ps(_mm256_mul_ps(f, f), accv[k]) : accv[k]);
        }
    }
}

AVX2 static void sum_avx2(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, const recon_dst *dst)
{
    int32_t J0, J1;
    recon_sum_common_range(src, n, jlo, jhi, &J0, &J1);
    if (dst->os != 1 || (dst->ov && dst->ovs != 1)) {
        J0 = J1 = jlo; /* strided outputs: element by element */
    }
    int32_t j = jlo;
    for (; j < J0; ++j) {
        sum_one(src, n, j, dst);
    }
    for (; j + 32 <= J1; j += 32) {
        sum_vec(src, n, j, 4, dst);
    }
    for (; j + 8 <= J1; j += 8) {
        sum_vec(src, n, j, 1, dst);
    }
    for (; j < jhi; ++j) {
        sum_one(src, n, j, dst);
    }
}

const recon_sum_fn recon_sum_avx2 = sum_avx2;

#else
const recon_sum_fn recon_sum_avx2 = 0;
#endif
