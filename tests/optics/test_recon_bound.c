/* The float error bound of the reconstruction's sum (docs/bases.md §5) over whole reconstructions: every value
 * within γ(n + 3)·f·Σ|w·g·c| and every variance within γ(n + 5)·f²·Σw²g²v of a double-precision evaluation of the same
 * plan (n = n_x·n_y source rows of the output, γ(k) = k·u/(1 − k·u), u = 2^-24), for each inner-sum kernel the CPU
 * has (portable, AVX2/FMA), the B-splines and the hat, both modes, both edge policies, outputs on and between the
 * nodes; the two kernels agree within the sum of their bounds. (tests/optics/test_recon_sum.c checks the inner sum
 * alone, with float weights.)
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "common/cpu_features.h"
#include "optics/recon_kernel.h"

#define U 5.9604644775390625e-8 /* 2^-24 */

static double gamma_k(int k)
{
    return k * U / (1.0 - k * U);
}

static float urand(unsigned *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (float)((double)(*s >> 8) / 16777216.0);
}

static fc_view4f_mut view4(float *p, const int64_t shape[4])
{
    return (fc_view4f_mut){p,
                           {shape[0], shape[1], shape[2], shape[3]},
                           {shape[1] * shape[2] * shape[3], shape[2] * shape[3], shape[3], 1}};
}

/* Source rows of position P along an axis: the taps of all its terms. */
static int axis_sources(const recon_axis *ax, int32_t P)
{
    int n = 0;
    for (int32_t t = 0; t < ax->nterms[P]; ++t) {
        n += ax->terms[(size_t)P * RECON_MAX_TERMS + (size_t)t].ntaps;
    }
    return n;
}

typedef struct result {
    float *o, *ov;
} result;

/* Check got against the double sum of the plan in x; returns the worst error as a fraction of its bound. */
static double check_bound(const recon_ctx *x, const float *e, const float *v, const result *got, int64_t *checked)
{
    const fc_scan_geometry *g = x->g;
    const int32_t W = g->width, H = g->height;
    const int64_t img = (int64_t)W * H;
    const int exact = x->p->mode == FC_RECON_EXACT;
    double worst = 0.0;
    for (int32_t P = 0; P < x->p->out_nx; ++P) {
        for (int32_t Q = 0; Q < x->p->out_ny; ++Q) {
            const int k = axis_sources(&x->ax, P) * axis_sources(&x->ay, Q);
            for (int32_t row = 0; row < H; ++row) {
                for (int32_t j = 0; j < W; ++j) {
                    const int64_t at = ((int64_t)P * x->p->out_ny + Q) * img + (int64_t)row * W + j;
                    if (isnan(got->o[at])) { /* NaN edge: needs unmeasured data (test_reconstruct checks where) */
                        EXPECT(isnan(got->ov[at]));
                        continue;
                    }
                    double s = 0, sa = 0, sv = 0;
                    for (int32_t tx = 0; tx < x->ax.nterms[P]; ++tx) {
                        const recon_term *mx = &x->ax.terms[(size_t)P * RECON_MAX_TERMS + (size_t)tx];
                        for (int32_t ty = 0; ty < x->ay.nterms[Q]; ++ty) {
                            const recon_term *my = &x->ay.terms[(size_t)Q * RECON_MAX_TERMS + (size_t)ty];
                            for (int32_t iy = 0; iy < my->ntaps; ++iy) {
                                for (int32_t ix = 0; ix < mx->ntaps; ++ix) {
                                    const int32_t r = row + my->tap_off[iy], c = j + mx->tap_off[ix];
                                    if (r < 0 || r >= H || c < 0 || c >= W) {
                                        continue; /* zero edge: counted as 0 */
                                    }
                                    const double w = mx->w * my->w * my->tap_w[iy] * mx->tap_w[ix];
                                    const double gi =
                                        x->inline_g ? (double)x->ginv[(size_t)r * (size_t)W + (size_t)c] : 1;
                                    const int64_t src =
                                        ((int64_t)mx->head * g->ny + my->head) * img + (int64_t)r * W + c;
                                    s += w * gi * (double)e[src];
                                    sa += fabs(w * gi * (double)e[src]);
                                    sv += w * w * gi * gi * (double)v[src];
                                }
                            }
                        }
                    }
                    const double f = exact ? (double)x->ginv[(size_t)row * (size_t)W + (size_t)j] : 1.0;
                    const double bound = gamma_k(k + 3) * f * sa, bound_v = gamma_k(k + 5) * f * f * sv;
                    const double err = fabs((double)got->o[at] - f * s), err_v = fabs((double)got->ov[at] - f * f * sv);
                    EXPECT(err <= bound);
                    EXPECT(err_v <= bound_v);
                    worst = fmax(worst, fmax(err / bound, err_v / bound_v));
                    ++*checked;
                }
            }
        }
    }
    return worst;
}

static void run_case(fc_basis_kind basis, fc_recon_mode mode, fc_recon_edge edge, int between_nodes)
{
    const fc_scan_geometry g = {.h = 0.03,
                                .d = 2.0,
                                .nx = 5,
                                .ny = 6,
                                .pitch_x = 0.01,
                                .pitch_y = 0.01,
                                .width = 37,
                                .height = 23}; /* h/p = 3 pixels; rows not a multiple of the vectors */
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.basis = basis;
    EXPECT_OK(fc_dual_default_spec(basis, &p.dual));
    p.mode = mode;
    p.edge = edge;
    if (between_nodes) { /* a finer, shifted output grid: 2 to 4 heads per axis */
        p.out_step_x = p.out_step_y = g.h / 2;
        p.out_x0 = g.x0 + g.h / 4;
        p.out_y0 = g.y0 + g.h / 3;
        p.out_nx = 8;
        p.out_ny = 9;
    }
    recon_ctx x;
    memset(&x, 0, sizeof x);
    x.g = &g;
    x.p = &p;
    EXPECT_OK(recon_ctx_init(&x, &g, &p));
    x.inline_g = mode == FC_RECON_APPROX; /* as fc_reconstruct sets it for the box sensor basis */

    const int64_t img = (int64_t)g.height * g.width, in_n = (int64_t)g.nx * g.ny * img;
    const int64_t out_n = (int64_t)p.out_nx * p.out_ny * img;
    float *e = malloc(sizeof(float) * (size_t)in_n), *v = malloc(sizeof(float) * (size_t)in_n);
    result res[2] = {{malloc(sizeof(float) * (size_t)out_n), malloc(sizeof(float) * (size_t)out_n)},
                     {malloc(sizeof(float) * (size_t)out_n), malloc(sizeof(float) * (size_t)out_n)}};
    EXPECT(e && v && res[0].o && res[0].ov && res[1].o && res[1].ov);
    if (e && v && res[0].o && res[0].ov && res[1].o && res[1].ov) {
        unsigned seed = 99u;
        for (int64_t k = 0; k < in_n; ++k) {
            e[k] = 0.5f + urand(&seed), v[k] = 1e-4f * (1.0f + urand(&seed));
        }
        const int64_t out_shape[4] = {p.out_nx, p.out_ny, g.height, g.width};
        const fc_view4f ev = {e, {g.nx, g.ny, g.height, g.width}, {g.ny * img, img, g.width, 1}};
        fc_view4f vv = ev;
        vv.data = v;
        const recon_sum_fn kernels[2] = {recon_sum_portable, recon_sum_avx2 && cpu_has_avx2_fma() ? recon_sum_avx2 : 0};
        const char *names[2] = {"portable", "AVX2/FMA"};
        for (int k = 0; k < 2 && kernels[k]; ++k) {
            fc_view4f_mut ov = view4(res[k].o, out_shape), ovv = view4(res[k].ov, out_shape);
            EXPECT_OK(recon_whole(&g, &p, &ev, &vv, &ov, &ovv, kernels[k]));
            int64_t checked = 0;
            const double worst = check_bound(&x, e, v, &res[k], &checked);
            EXPECT(checked > 0);
            fprintf(stderr, "basis %d, %s, %s edge, %s, %s: %lld samples, worst error %.3f of the bound\n", (int)basis,
                    mode == FC_RECON_EXACT ? "exact" : "approx", edge == FC_EDGE_NAN ? "NaN" : "zero",
                    between_nodes ? "between nodes" : "at nodes", names[k], (long long)checked, worst);
        }
        if (kernels[1]) { /* the same sums, other roundings: within the sum of both bounds (data and weights ≥ 0) */
            int32_t kmax = 0;
            for (int32_t P = 0; P < p.out_nx; ++P) {
                for (int32_t Q = 0; Q < p.out_ny; ++Q) {
                    const int32_t k = axis_sources(&x.ax, P) * axis_sources(&x.ay, Q);
                    kmax = k > kmax ? k : kmax;
                }
            }
            int differ = 0;
            for (int64_t k = 0; k < out_n; ++k) {
                const double a = res[0].o[k], b = res[1].o[k], av = res[0].ov[k], bv = res[1].ov[k];
                differ += !(isnan(a) && isnan(b)) && !(fabs(a - b) <= 2.0 * gamma_k(kmax + 3) * fabs(a) * (1 + 1e-6));
                differ +=
                    !(isnan(av) && isnan(bv)) && !(fabs(av - bv) <= 2.0 * gamma_k(kmax + 5) * fabs(av) * (1 + 1e-6));
            }
            EXPECT(differ == 0);
        }
    }
    free(e);
    free(v);
    for (int k = 0; k < 2; ++k) {
        free(res[k].o);
        free(res[k].ov);
    }
    recon_ctx_free(&x);
}

int main(void)
{
    const fc_basis_kind bases[3] = {FC_BASIS_HAT, FC_BASIS_BSPLINE2, FC_BASIS_BSPLINE3};
    for (int b = 0; b < 3; ++b) {
        for (int mode = 0; mode < 2; ++mode) {
            for (int edge = 0; edge < 2; ++edge) {
                for (int between = 0; between < 2; ++between) {
                    run_case(bases[b], mode ? FC_RECON_APPROX : FC_RECON_EXACT, edge ? FC_EDGE_ZERO : FC_EDGE_NAN,
                             between);
                }
            }
        }
    }
    TEST_DONE();
}
