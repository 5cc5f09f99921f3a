/* The reconstruction's inner sum, portable C (recon_sum.h): a per-source pass over a row of accumulators in L1
 * that the compiler vectorises for the baseline instruction set, and an element-by-element loop for the edges and
 * strided data with the same arithmetic, acc = acc + w·x.
 * SPDX-License-Identifier: MIT */
#include "optics/recon_sum.h"

#define CHUNK 256 /* accumulators per pass: two float rows in L1 */

void recon_sum_common_range(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, int32_t *J0, int32_t *J1)
{
    int32_t a = jlo, b = jhi, unit = 1;
    for (int32_t t = 0; t < n; ++t) {
        a = src[t].lo > a ? src[t].lo : a;
        b = src[t].hi < b ? src[t].hi : b;
        unit &= src[t].cstride == 1 && (!src[t].v || src[t].vstride == 1);
    }
    if (!unit || a >= b) {
        a = b = jlo;
    }
    *J0 = a;
    *J1 = b;
}

static inline float madd(float w, float x, float acc)
{
    return acc + w * x;
}

#define RECON_TARGET
#define RECON_MADD madd
#include "optics/recon_sum_one.h"

/* Elements [j0, j0 + len) (len ≤ CHUNK), every source covering them with unit strides. */
static void sum_chunk(const recon_src *src, int32_t n, int32_t j0, int32_t len, const recon_dst *dst)
{
    float acc[CHUNK], accv[CHUNK];
    for (int32_t k = 0; k < len; ++k) {
        acc[k] = accv[k] = 0.0f;
    }
    for (int32_t t = 0; t < n; ++t) {
        const float *restrict c = src[t].c + j0, *restrict g = src[t].g ? src[t].g + j0 : 0;
        const float w = src[t].w;
        if (g) {
            for (int32_t k = 0; k < len; ++k) {
                acc[k] = madd(w, g[k] * c[k], acc[k]);
            }
        } else {
            for (int32_t k = 0; k < len; ++k) {
                acc[k] = madd(w, c[k], acc[k]);
            }
        }
        if (dst->ov) {
            const float *restrict v = src[t].v + j0;
            const float ww = src[t].ww;
            if (g) {
                for (int32_t k = 0; k < len; ++k) {
                    accv[k] = madd(ww, g[k] * (g[k] * v[k]), accv[k]);
                }
            } else {
                for (int32_t k = 0; k < len; ++k) {
                    accv[k] = madd(ww, v[k], accv[k]);
                }
            }
        }
    }
    const float *restrict f = dst->f ? dst->f + j0 : 0;
    float *o = dst->o + j0 * dst->os;
    for (int32_t k = 0; k < len; ++k) {
        o[k * dst->os] = f ? f[k] * acc[k] : acc[k];
    }
    if (dst->ov) {
        float *ov = dst->ov + j0 * dst->ovs;
        for (int32_t k = 0; k < len; ++k) {
            ov[k * dst->ovs] = f ? (f[k] * f[k]) * accv[k] : accv[k];
        }
    }
}

void recon_sum_portable(const recon_src *src, int32_t n, int32_t jlo, int32_t jhi, const recon_dst *dst)
{
    int32_t J0, J1;
    recon_sum_common_range(src, n, jlo, jhi, &J0, &J1);
    for (int32_t j = jlo; j < J0; ++j) {
        sum_one(src, n, j, dst);
    }
    for (int32_t j = J0; j < J1; j += CHUNK) {
        sum_chunk(src, n, j, J1 - j < CHUNK ? J1 - j : CHUNK, dst);
    }
    for (int32_t j = J1; j < jhi; ++j) {
        sum_one(src, n, j, dst);
    }
}
