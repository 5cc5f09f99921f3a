/* The reconstruction's inner sum with AVX2/FMA (recon_sum.h): 32 output elements at a time in registers across
 * all sources (four independent chains hide the FMA latency), acc = fma(w, x, acc) with one rounding; a row's
 * values first, then its variance, so that only one array's source rows stream at a time (with both at once a
 * B-spline row read 18 rows together, measurably slower); the edges, the rest of a row and strided data element by
 * element with the same fused operation, so every element gets the same value however the row is cut. Whole cache
 * lines of the outputs of a row that starts on a cache line get streaming stores (sum_range); the caller orders
 * them (sfence) before it hands the rows to another thread.
 * SPDX-License-Identifier: MIT */
#include "optics/recon_sum.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define AVX2       __attribute__((target("avx2,fma")))
#define STREAM_MIN 128 /* elements of a range from which on its whole cache lines get streaming stores */

#define RECON_TARGET AVX2
#define RECON_MADD   __builtin_fmaf
#include "optics/recon_sum_one.h"

/* Elements [j, j + 8·K) (K ≤ 4) of the values (var = 0) or of the variance (var = 1), every source covering them
 * with unit strides; outputs contiguous; `stream`: store them with streaming stores (o + j 32-byte aligned). */
AVX2 __attribute__((always_inline)) static inline void sum_vec(const recon_src *src, int32_t n, int32_t j, int K,
                                                               int var, const recon_dst *dst, int stream)
{
    __m256 acc[4];
#pragma GCC unroll 4
    for (int k = 0; k < 4; ++k) {
        acc[k] = _mm256_setzero_ps();
    }
    for (int32_t t = 0; t < n; ++t) {
        const recon_src *s = &src[t];
        const __m256 w = _mm256_set1_ps(var ? s->ww : s->w);
        const float *c = (var ? s->v : s->c) + j, *g = s->g ? s->g + j : 0;
#pragma GCC unroll 4
        for (int k = 0; k < K; ++k) {
            __m256 ck = _mm256_loadu_ps(c + 8 * k);
            if (g) {
                const __m256 gk = _mm256_loadu_ps(g + 8 * k);
                ck = var ? _mm256_mul_ps(gk, _mm256_mul_ps(gk, ck)) : _mm256_mul_ps(gk, ck);
            }
            acc[k] = _mm256_fmadd_ps(w, ck, acc[k]);
        }
    }
    float *o = (var ? dst->ov : dst->o) + j;
#pragma GCC unroll 4
    for (int k = 0; k < K; ++k) {
        if (dst->f) {
            const __m256 f = _mm256_loadu_ps(dst->f + j + 8 * k);
            acc[k] = _mm256_mul_ps(var ? _mm256_mul_ps(f, f) : f, acc[k]);
        }
        if (stream) {
            _mm256_stream_ps(o + 8 * k, acc[k]);
        } else {
            _mm256_storeu_ps(o + 8 * k, acc[k]);
        }
    }
}

/* The vector range [J0, J1) of the values or the variance, 32 and then 8 elements at a time; returns where it
 * stopped (the scalar rest follows). A range of a few cache lines or more is written from its first whole cache
 * line on with streaming stores, 32 elements (two lines) at a time: nothing reads an output again, and a plain
 * store first reads the line it fills. The elements before that line get plain 8-element vectors, the last of
 * which may overlap the one before it (those elements are computed twice, with the same bits) but never a
 * streamed line. Only rows that start on a cache line stream: where a row's last line is also the next row's first
 * (numpy's large arrays start 16 bytes past a line), streaming the lines between made box and hat 8–42 % slower
 * (docs/bases.md §5). */
AVX2 static int32_t sum_range(const recon_src *src, int32_t n, int32_t J0, int32_t J1, int var, const recon_dst *dst)
{
    int32_t j = J0;
    const float *o = var ? dst->ov : dst->o;
    if (J1 - J0 >= STREAM_MIN && ((uintptr_t)o & 63u) == 0) {
        const int32_t past = (int32_t)(((uintptr_t)(o + J0) & 63u) / sizeof(float)); /* elements past a line start */
        int32_t line = past ? J0 + 16 - past : J0;
        line += line - J0 > 0 && line - J0 < 8 ? 16 : 0; /* room for one whole plain vector before it */
        for (; j + 8 <= line; j += 8) {
            sum_vec(src, n, j, 1, var, dst, 0);
        }
        if (j < line) {
            sum_vec(src, n, line - 8, 1, var, dst, 0);
        }
        for (j = line; j + 32 <= J1; j += 32) {
            sum_vec(src, n, j, 4, var, dst, 1);
        }
    }
    for (; j + 32 <= J1; j += 32) {
        sum_vec(src, n, j, 4, var, dst, 0);
    }
    for (; j + 8 <= J1; j += 8) {
        sum_vec(src, n, j, 1, var, dst, 0);
    }
    return j;
}

AVX2 static void sum_avx2(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, const recon_dst *dst)
{
    int32_t J0, J1;
    recon_sum_common_range(src, n, jlo, jhi, &J0, &J1);
    if (dst->os != 1 || (dst->ov && dst->ovs != 1)) {
        J0 = J1 = jlo; /* strided outputs: element by element */
    }
    for (int32_t j = jlo; j < J0; ++j) {
        sum_one(src, n, j, dst);
    }
    /* the values, then the variance: half the rows streaming at once (the hardware prefetchers track few) */
    const int32_t rest = sum_range(src, n, J0, J1, 0, dst);
    if (dst->ov) {
        (void)sum_range(src, n, J0, J1, 1, dst);
    }
    for (int32_t j = rest; j < jhi; ++j) {
        sum_one(src, n, j, dst);
    }
}

const recon_sum_fn recon_sum_avx2 = sum_avx2;

#else
const recon_sum_fn recon_sum_avx2 = 0;
#endif
