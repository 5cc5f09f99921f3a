/* The reconstruction's inner sum for one element j, from the sources that cover it: the edges, the rest of a row
 * and strided data. Included by each kernel (recon_sum.c, recon_sum_avx2.c) after it defines RECON_TARGET (its
 * function attributes) and RECON_MADD(w, x, acc) (its multiply-add: the portable a + w·x or the fused one), so
 * that the element loop has the very arithmetic of that kernel's vector loop and one body.
 * SPDX-License-Identifier: MIT */
#if !defined(RECON_TARGET) || !defined(RECON_MADD)
#error "define RECON_TARGET and RECON_MADD before including recon_sum_one.h"
#endif

RECON_TARGET static void sum_one(const recon_src *src, int32_t n, int32_t j, const recon_dst *dst)
{
    float acc = 0.0f, accv = 0.0f;
    for (int32_t t = 0; t < n; ++t) {
        const recon_src *s = &src[t];
        if (j < s->lo || j >= s->hi) {
            continue;
        }
        const float gj = s->g ? s->g[j] : 1.0f;
        acc = RECON_MADD(s->w, s->g ? gj * s->c[j * s->cstride] : s->c[j * s->cstride], acc);
        if (dst->ov) {
            accv = RECON_MADD(s->ww, s->g ? gj * (gj * s->v[j * s->vstride]) : s->v[j * s->vstride], accv);
        }
    }
    const float f = dst->f ? dst->f[j] : 1.0f;
    dst->o[j * dst->os] = dst->f ? f * acc : acc;
    if (dst->ov) {
        dst->ov[j * dst->ovs] = dst->f ? (f * f) * accv : accv;
    }
}
