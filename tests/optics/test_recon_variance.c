/* Variance propagation of fc_reconstruct() against a Monte-Carlo estimate: independent Gaussian pixel noise with a
 * per-pixel σ², N = 400 noisy reconstructions; every sample variance must lie within 6 standard errors
 * (√(2/(N−1)) relative) of the propagated variance, and their mean ratio within 2 %.
 * SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "recon_synth.h"

#define TRIALS 400

static double gauss(uint64_t *s)
{
    double u[2];
    for (int k = 0; k < 2; ++k) { /* xorshift64* → (0, 1) */
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        u[k] = ((double)((*s * 2685821657736338717ull) >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(6.283185307179586 * u[1]);
}

static void run_mc(fc_recon_mode mode, fc_basis_kind basis, int refine)
{
    fc_scan_geometry g = {.h = 0.2,
                          .d = 1.5,
                          .x0 = 0.0,
                          .y0 = 0.0,
                          .nx = 4,
                          .ny = 3,
                          .pitch_x = 0.05,
                          .pitch_y = 0.05,
                          .width = 16,
                          .height = 12};
    const size_t nin = synth_index(&g, g.nx, 0, 0, 0);
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.mode = mode;
    p.basis = basis;
    p.threads = 2;
    p.edge = FC_EDGE_ZERO;
    p.out_step_x = p.out_step_y = g.h / refine;
    p.out_nx = (g.nx - 1) * refine + 1;
    p.out_ny = (g.ny - 1) * refine + 1;
    const size_t nout = (size_t)p.out_nx * p.out_ny * g.height * g.width;
    float *e = malloc(sizeof(float) * nin), *noisy = malloc(sizeof(float) * nin), *var = malloc(sizeof(float) * nin);
    float *out = malloc(sizeof(float) * nout), *pv = malloc(sizeof(float) * nout);
    double *sum = calloc(nout, sizeof(double)), *sum2 = calloc(nout, sizeof(double));
    EXPECT(e && noisy && var && out && pv && sum && sum2);
    uint64_t seed = 0x9E3779B97F4A7C15ull + (uint64_t)basis;
    for (size_t i = 0; i < nin; ++i) {
        e[i] = (float)(1.0 + 0.5 * gauss(&seed));
        var[i] = (float)(1e-4 * (1.0 + (double)(i % 5))); /* σ² varies per pixel */
    }
    fc_view4f ev = synth_view(e, &g, g.nx, g.ny), vv = synth_view(var, &g, g.nx, g.ny);
    fc_view4f nv = synth_view(noisy, &g, g.nx, g.ny);
    fc_view4f_mut ov = synth_view_mut(out, &g, p.out_nx, p.out_ny), pvv = synth_view_mut(pv, &g, p.out_nx, p.out_ny);
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, &vv, &ov, &pvv));
    for (int t = 0; t < TRIALS; ++t) {
        for (size_t i = 0; i < nin; ++i) {
            noisy[i] = e[i] + (float)(sqrt((double)var[i]) * gauss(&seed));
        }
        EXPECT_OK(fc_reconstruct(&g, &p, &nv, NULL, &ov, NULL));
        for (size_t k = 0; k < nout; ++k) {
            sum[k] += out[k];
            sum2[k] += (double)out[k] * out[k];
        }
    }
    const double se = sqrt(2.0 / (TRIALS - 1));
    double ratio_sum = 0.0, worst = 0.0;
    size_t n = 0;
    for (size_t k = 0; k < nout; ++k) {
        if (!(pv[k] > 0)) {
            continue;
        }
        const double mean = sum[k] / TRIALS, sv = (sum2[k] - TRIALS * mean * mean) / (TRIALS - 1);
        const double ratio = sv / pv[k];
        EXPECT(fabs(ratio - 1.0) < 6.0 * se);
        worst = fmax(worst, fabs(ratio - 1.0) / se);
        ratio_sum += ratio;
        ++n;
    }
    EXPECT(n > nout / 2);
    EXPECT(fabs(ratio_sum / (double)n - 1.0) < 0.02);
    printf("variance %-6s %-9s out/h=%d: %zu samples, mean MC/propagated %.4f, worst %.2f standard errors\n",
           mode == FC_RECON_EXACT ? "exact" : "approx", fc_basis_name(basis), refine, n, ratio_sum / (double)n, worst);
    free(e);
    free(noisy);
    free(var);
    free(out);
    free(pv);
    free(sum);
    free(sum2);
}

/* The values do not depend on whether the variance is asked for: the same bits. The sensor is wide enough that
 * the two calls block a B-spline's rows differently (reconstruct.c sizes a block by the bytes it keeps cached: 16
 * rows without the variance here, 8 with it; the hat's 32 either way), and the AVX2 sum does the values and the
 * variance in separate passes. */
static void values_without_variance(fc_recon_mode mode, fc_basis_kind basis)
{
    fc_scan_geometry g = {.h = 0.03,
                          .d = 20.0,
                          .x0 = 0.0,
                          .y0 = 0.0,
                          .nx = 4,
                          .ny = 4,
                          .pitch_x = 0.01,
                          .pitch_y = 0.01,
                          .width = 8192,
                          .height = 24};
    const size_t n = synth_index(&g, g.nx, 0, 0, 0);
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.mode = mode;
    p.basis = basis;
    float *e = malloc(sizeof(float) * n), *var = malloc(sizeof(float) * n), *out = malloc(sizeof(float) * n);
    float *out_var = malloc(sizeof(float) * n), *alone = malloc(sizeof(float) * n);
    EXPECT(e && var && out && out_var && alone);
    uint64_t seed = 0x2545F4914F6CDD1Dull + (uint64_t)basis;
    for (size_t i = 0; i < n; ++i) {
        e[i] = (float)(1.0 + 0.25 * gauss(&seed));
        var[i] = (float)(1e-4 * (1.0 + (double)(i % 7)));
    }
    fc_view4f ev = synth_view(e, &g, g.nx, g.ny), vv = synth_view(var, &g, g.nx, g.ny);
    fc_view4f_mut ov = synth_view_mut(out, &g, g.nx, g.ny), ovv = synth_view_mut(out_var, &g, g.nx, g.ny);
    fc_view4f_mut av = synth_view_mut(alone, &g, g.nx, g.ny);
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, &vv, &ov, &ovv));
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &av, NULL));
    size_t differ = 0, finite = 0;
    for (size_t i = 0; i < n; ++i) {
        differ += memcmp(&out[i], &alone[i], sizeof(float)) != 0;
        finite += isfinite(out[i]) && out_var[i] > 0;
    }
    EXPECT(differ == 0);
    EXPECT(finite > n / 8); /* the comparison covers computed samples, not only the NaN rim */
    printf("values with and without variance, %-6s %-9s: %zu of %zu differ (%zu computed)\n",
           mode == FC_RECON_EXACT ? "exact" : "approx", fc_basis_name(basis), differ, n, finite);
    free(e);
    free(var);
    free(out);
    free(out_var);
    free(alone);
}

int main(void)
{
    values_without_variance(FC_RECON_EXACT, FC_BASIS_BSPLINE3);
    values_without_variance(FC_RECON_APPROX, FC_BASIS_BSPLINE3);
    values_without_variance(FC_RECON_APPROX, FC_BASIS_HAT);
    run_mc(FC_RECON_EXACT, FC_BASIS_HAT, 1);
    run_mc(FC_RECON_EXACT, FC_BASIS_BSPLINE3, 3);
    run_mc(FC_RECON_APPROX, FC_BASIS_BELL, 2);
    run_mc(FC_RECON_APPROX, FC_BASIS_BSPLINE2, 1);
    TEST_DONE();
}
