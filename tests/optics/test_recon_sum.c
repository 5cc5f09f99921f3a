/* The reconstruction's inner sum (host/src/optics/recon_sum.h), each implementation the CPU can run: every element
 * gets the same bits however the row is cut (one call or two, or starting at any element of a row that starts on a
 * cache line, where the AVX2 sum streams whole lines), whatever the strides of the sources and outputs, nothing
 * outside the range is written, and the result is within the float error bound of docs/reconstruction.md §5 of a
 * double-precision sum.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "common/cpu_features.h"
#include "optics/recon_sum.h"

#define W     331 /* not a multiple of the vector widths; the covered range (W − PAD) spans many cache lines */
#define NSRC  9
#define PAD   64           /* room for the sources' shifts */
#define EPS_F 5.9604645e-8 /* 2^-24 */

static float g_c[NSRC][W + 2 * PAD], g_v[NSRC][W + 2 * PAD], g_g[NSRC][W + 2 * PAD], g_f[W];
static float g_cs[NSRC][2 * (W + 2 * PAD)], g_vs[NSRC][2 * (W + 2 * PAD)]; /* the same data at stride 2 */

static float frand(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (float)((*s >> 8) & 0xffff) / 65536.0f;
}

/* Sources over the data, shifted by −PAD/2 .. PAD/2 with matching covered ranges; strided: read the stride-2 copy. */
static void make_sources(recon_src *src, int with_g, int with_v, int strided)
{
    for (int t = 0; t < NSRC; ++t) {
        const int32_t off = (int32_t)(t * 13 % (PAD + 1)) - PAD / 2;
        src[t] = (recon_src){
            .c = strided ? g_cs[t] + 2 * (PAD + off) : g_c[t] + PAD + off,
            .v = with_v ? (strided ? g_vs[t] + 2 * (PAD + off) : g_v[t] + PAD + off) : NULL,
            .g = with_g ? g_g[t] + PAD + off : NULL,
            .cstride = strided ? 2 : 1,
            .vstride = strided ? 2 : 1,
            .w = (t % 4 == 3 ? -0.25f : 1.0f) * (0.1f + (float)t / NSRC),
            .lo = off < 0 ? -off : 0,
            .hi = off > 0 ? W - off : W,
        };
        src[t].ww = src[t].w * src[t].w;
    }
}

static void check_kernel(const char *name, recon_sum_fn sum, float *ref_o, float *ref_ov, int first)
{
    static float o1[W], ov1[W], o2[3 * W], ov2[3 * W];
    recon_src src[NSRC];
    for (int variant = 0; variant < 4; ++variant) {
        const int with_g = variant & 1, use_f = variant >> 1;
        make_sources(src, with_g, 1, 0);
        recon_dst dst = {.o = o1, .ov = ov1, .os = 1, .ovs = 1, .f = use_f ? g_f : NULL};
        sum(src, NSRC, 0, W, &dst);
        /* cut in two at an odd place, strided sources and outputs: the same bits */
        make_sources(src, with_g, 1, 1);
        recon_dst dst2 = {.o = o2, .ov = ov2, .os = 3, .ovs = 3, .f = dst.f};
        sum(src, NSRC, 0, 77, &dst2);
        sum(src, NSRC, 77, W, &dst2);
        int differ = 0;
        for (int j = 0; j < W; ++j) {
            differ += memcmp(&o1[j], &o2[3 * j], sizeof(float)) != 0 || memcmp(&ov1[j], &ov2[3 * j], sizeof(float));
        }
        EXPECT(differ == 0);
        /* against a double sum: |error| ≤ (n + 3)·2^-24·Σ|w·x|·f (docs/reconstruction.md §5) */
        double worst = 0.0;
        for (int j = 0; j < W; ++j) {
            double s = 0, sa = 0, sv = 0, sva = 0;
            for (int t = 0; t < NSRC; ++t) {
                if (j < src[t].lo || j >= src[t].hi) {
                    continue;
                }
                const double gj = with_g ? (double)src[t].g[j] : 1.0;
                const double x = gj * (double)src[t].c[j * 2], xv = gj * gj * (double)src[t].v[j * 2];
                s += (double)src[t].w * x;
                sa += fabs((double)src[t].w * x);
                sv += (double)src[t].ww * xv;
                sva += (double)src[t].ww * xv;
            }
            const double f = use_f ? (double)g_f[j] : 1.0;
            const double bound = (NSRC + 3) * EPS_F * sa * f, bound_v = (NSRC + 4) * EPS_F * sva * f * f;
            const double err = fabs((double)o1[j] - f * s), err_v = fabs((double)ov1[j] - f * f * sv);
            EXPECT(err <= bound);
            EXPECT(err_v <= bound_v);
            worst = fmax(worst, fmax(err / bound, err_v / bound_v));
            if (variant == 3) {
                if (first) {
                    ref_o[j] = o1[j];
                    ref_ov[j] = ov1[j];
                } else { /* the other kernel: the same sum, another rounding: within twice the bound */
                    EXPECT(fabs((double)o1[j] - (double)ref_o[j]) <= 2 * bound);
                    EXPECT(fabs((double)ov1[j] - (double)ref_ov[j]) <= 2 * bound_v);
                }
            }
        }
        fprintf(stderr,
                "%s, variant %d: bit-identical when cut and strided (%d differ); worst error %.2f of the "
                "bound\n",
                name, variant, differ, worst);
        /* rows that start on a cache line, the range starting at each of the 16 elements of a line: the same bits
         * as the strided (element by element) call, nothing written before the range */
        _Alignas(64) static float oa[W], ova[W];
        make_sources(src, with_g, 1, 0);
        int streamed_differ = 0, outside = 0;
        for (int32_t k = 0; k < 16; ++k) {
            const int32_t a = PAD / 2 + k;
            for (int j = 0; j < W; ++j) {
                oa[j] = ova[j] = -1.0f;
            }
            recon_dst dsta = {.o = oa, .ov = ova, .os = 1, .ovs = 1, .f = dst.f};
            sum(src, NSRC, a, W, &dsta);
            for (int j = 0; j < W; ++j) {
                if (j < a) {
                    outside += oa[j] != -1.0f || ova[j] != -1.0f;
                } else {
                    streamed_differ += memcmp(&oa[j], &o2[3 * j], sizeof(float)) != 0 ||
                                       memcmp(&ova[j], &ov2[3 * j], sizeof(float)) != 0;
                }
            }
        }
        EXPECT(streamed_differ == 0);
        EXPECT(outside == 0);
    }
}

int main(void)
{
    unsigned s = 7;
    for (int t = 0; t < NSRC; ++t) {
        for (int j = 0; j < W + 2 * PAD; ++j) {
            g_c[t][j] = 0.5f + frand(&s);
            g_v[t][j] = 1e-4f * (1.0f + frand(&s));
            g_g[t][j] = 400.0f * (1.0f + 0.1f * frand(&s));
            g_cs[t][2 * j] = g_c[t][j];
            g_vs[t][2 * j] = g_v[t][j];
            g_cs[t][2 * j + 1] = g_vs[t][2 * j + 1] = NAN; /* never read */
        }
    }
    for (int j = 0; j < W; ++j) {
        g_f[j] = 400.0f * (1.0f + 0.1f * frand(&s));
    }
    static float ref_o[W], ref_ov[W];
    check_kernel("portable", recon_sum_portable, ref_o, ref_ov, 1);
    if (recon_sum_avx2 && cpu_has_avx2_fma()) {
        check_kernel("AVX2/FMA", recon_sum_avx2, ref_o, ref_ov, 0);
    } else {
        fprintf(stderr, "no AVX2/FMA on this CPU or build: the portable kernel only\n");
    }
    TEST_DONE();
}
