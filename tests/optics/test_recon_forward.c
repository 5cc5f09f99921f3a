/* Exact reconstruction of measurements made by the forward model (forward.h), for an interpolating and a
 * non-interpolating basis (compact duals) and an LED source: (1) it equals the L̃ evaluated independently
 * (recon_synth.h) from the same pixel averages to float precision; (2) it matches the L̃ of the forward model's
 * independent ground-truth projection within the forward model's own forward-vs-ground-truth accuracy (which is the
 * limit here: ~1e-3 at the integration order affordable in a unit test, 9e-5 at order 8; docs/bases.md §5).
 * SPDX-License-Identifier: MIT */
#include <stdio.h>

#include "check.h"
#include "filtercam/forward.h"
#include "recon_synth.h"

static void run(fc_basis_kind basis, const fc_dual_spec *dual, const fc_source *src, const char *label)
{
    fc_scan_geometry g = {.h = 1.1,
                          .d = 8.0,
                          .x0 = -1.2,
                          .y0 = -1.2,
                          .nx = 3,
                          .ny = 3,
                          .pitch_x = 0.4,
                          .pitch_y = 0.4,
                          .width = 7,
                          .height = 6};
    synth s;
    EXPECT_OK(synth_init(&s, &g, basis, dual, FC_BASIS_BOX, 1, 1u));
    fc_head_filter filter = {.fx = &s.dual, .fy = NULL, .scaling = FC_FILTER_DUAL, .kappa = 0.0};
    fc_forward_options opt;
    EXPECT_OK(fc_forward_options_default(&opt));
    opt.pixel = FC_PIXEL_AVERAGE;
    opt.order = 4;
    opt.sub_order = 2;
    opt.threads = 2;
    const size_t nimg = (size_t)g.width * g.height, n = nimg * g.nx * g.ny;
    double *e = malloc(sizeof(double) * n), *gt = malloc(sizeof(double) * nimg), *gt_all = malloc(sizeof(double) * n);
    EXPECT(e && gt && gt_all);
    for (int m = 0; m < g.nx; ++m) {
        for (int k = 0; k < g.ny; ++k) {
            EXPECT_OK(fc_forward_image(src, &g, m, k, &filter, &opt, e + synth_index(&g, m, k, 0, 0), nimg));
            EXPECT_OK(fc_ground_truth_image(src, &g, m, k, &filter, FC_GT_EXACT, &opt, gt, nimg));
            for (size_t i = 0; i < nimg; ++i) {
                s.coef[synth_index(&g, m, k, 0, 0) + i] = gt_all[synth_index(&g, m, k, 0, 0) + i] = gt[i];
                s.e[synth_index(&g, m, k, 0, 0) + i] = (float)e[synth_index(&g, m, k, 0, 0) + i];
            }
        }
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.basis = basis;
    p.dual = *dual;
    p.threads = 2;
    p.out_step_x = p.out_step_y = g.h / 2;
    p.out_nx = 2 * (g.nx - 1) + 1;
    p.out_ny = 2 * (g.ny - 1) + 1;
    const size_t nout = (size_t)p.out_nx * p.out_ny * nimg;
    float *got = malloc(sizeof(float) * nout), *want_gt = malloc(sizeof(float) * nout);
    float *want_e = malloc(sizeof(float) * nout);
    EXPECT(got && want_gt && want_e);
    synth_expected(&s, &p, want_gt); /* L̃ from the ground-truth coefficients */
    for (size_t i = 0; i < n; ++i) {
        s.coef[i] = s.e[i];
    }
    synth_expected(&s, &p, want_e); /* L̃ from the measured pixel averages (the exact-Ψ coefficients) */
    fc_view4f ev = synth_view(s.e, &g, g.nx, g.ny);
    fc_view4f_mut ov = synth_view_mut(got, &g, p.out_nx, p.out_ny);
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &ov, NULL));
    double err_e = 0.0, err_gt = 0.0, den = 0.0, fwd = 0.0, fden = 0.0;
    size_t valid = 0;
    for (int m = 0; m < g.nx; ++m) {
        for (int k = 0; k < g.ny; ++k) {
            for (size_t i = 0; i < nimg; ++i) {
                const double gtv = gt_all[synth_index(&g, m, k, 0, 0) + i];
                fden = fmax(fden, fabs(gtv));
                fwd = fmax(fwd, fabs(e[synth_index(&g, m, k, 0, 0) + i] - gtv));
            }
        }
    }
    for (size_t i = 0; i < nout; ++i) {
        den = fmax(den, fabs(want_gt[i]));
        if (isnan(got[i])) {
            continue;
        }
        ++valid;
        err_e = fmax(err_e, fabs((double)got[i] - want_e[i]));
        err_gt = fmax(err_gt, fabs((double)got[i] - want_gt[i]));
    }
    /* Σ_m |Φ| ≤ 1 for these non-negative bases: the reconstruction cannot amplify the forward model's error */
    printf(
        "forward model %-9s %-10s: |rec − L̃(E)| %.2e, |rec − L̃(GT)| %.2e rel; forward vs GT %.2e rel; %zu/%zu valid\n",
        fc_basis_name(basis), label, err_e / den, err_gt / den, fwd / fden, valid, nout);
    EXPECT(den > 0.0 && fden > 0.0);
    EXPECT(valid > nout / 20);
    EXPECT(err_e / den < 2e-6);
    EXPECT(err_gt / den <= 1.05 * fwd / fden + 2e-6);
    EXPECT(fwd / fden < 3e-3);
    free(want_e);
    free(want_gt);
    free(gt_all);
    free(got);
    free(e);
    free(gt);
    synth_free(&s);
}

int main(void)
{
    fc_source led;
    fc_pose lpose = {.centre = {-0.5, 0.4, 25.0}, .normal = {0.0, 0.0, -1.0}, .rotation = 0.0};
    EXPECT_OK(fc_source_led(&led, &lpose, 3.0, 4.0, 2.0));
    fc_dual_spec hat_dual = {
        .kind = FC_DUAL_COMPACT, .half_width = 1.0, .gen_degree = 1, .refine = 2, .objective = FC_DUAL_MIN_L2};
    fc_dual_spec b2_dual = {
        .kind = FC_DUAL_COMPACT, .half_width = 2.25, .gen_degree = 2, .refine = 2, .objective = FC_DUAL_MIN_L2};
    run(FC_BASIS_HAT, &hat_dual, &led, "LED cos^4");
    run(FC_BASIS_BSPLINE2, &b2_dual, &led, "LED cos^4");
    TEST_DONE();
}
