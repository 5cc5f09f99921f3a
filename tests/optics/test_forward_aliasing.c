/* Test (3) of issue 5, aliasing: a panel with stripes finer than the position spacing h, measured through the
 * dual filters (correct filtering) and through pinholes (Φ′ = δ, point sampling). Against the ground-truth
 * projection L̃ the pinhole measurement has at least 10× the L2 error of the filtered one — as coefficients and
 * after the exact reconstruction (fc_reconstruct, Eq. 7). Prints the table.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "filtercam/reconstruct.h"
#include "forward_ref.h"

#define NX   5
#define NY   3
#define W    7
#define H    7
#define NIMG (W * H)
#define NALL (NX * NY * NIMG)

/* d = 40 mm: a pixel's footprint on the panel (p·z/d = 0.08 mm) is well below the stripe period, so pinholes see
 * the stripes themselves */
static const fc_scan_geometry geom = {.h = 1.0,
                                      .d = 40.0,
                                      .x0 = -2.0,
                                      .y0 = -1.0,
                                      .nx = NX,
                                      .ny = NY,
                                      .pitch_x = 0.4,
                                      .pitch_y = 0.4,
                                      .width = W,
                                      .height = H};

/* ‖a − b‖₂/‖b‖₂ over the entries where both are finite. */
static double rel_l2(const double *a, const double *b, size_t n)
{
    double num = 0.0, den = 0.0;
    for (size_t i = 0; i < n; ++i) {
        if (!isfinite(a[i]) || !isfinite(b[i])) {
            continue;
        }
        num += (a[i] - b[i]) * (a[i] - b[i]);
        den += b[i] * b[i];
    }
    return sqrt(num / den);
}

/* Exact reconstruction (at the head grid) of a scan of coefficients / pixel averages, into out (double). */
static int reconstruct(fc_basis_kind basis, const fc_dual_spec *spec, const double *e, double *out)
{
    static float ef[NALL], of[NALL];
    for (size_t i = 0; i < NALL; ++i) {
        ef[i] = (float)e[i];
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&geom, &p));
    p.basis = basis;
    p.dual = *spec;
    p.threads = 2;
    const fc_view4f ev = {ef, {NX, NY, H, W}, {NY * NIMG, NIMG, W, 1}};
    fc_view4f_mut ov = {of, {NX, NY, H, W}, {NY * NIMG, NIMG, W, 1}};
    const fc_result r = fc_reconstruct(&geom, &p, &ev, NULL, &ov, NULL);
    EXPECT_OK(r);
    int valid = 0;
    for (size_t i = 0; i < NALL; ++i) {
        out[i] = of[i], valid += isfinite(of[i]);
    }
    return valid;
}

int main(void)
{
    /* stripes of period 0.3 mm (= 0.3·h) on a panel 8 mm above S, facing it */
    static double stripes[80];
    for (int i = 0; i < 80; ++i) {
        stripes[i] = (i & 1) ? 0.0 : 1.0;
    }
    const fc_pose pose = ref_pose_down(0.03, 0.0, 8.0, 0.0);
    fc_source panel;
    EXPECT_OK(fc_source_panel(&panel, &pose, 12.0, 9.0, stripes, 80, 1, FC_INTERP_NEAREST, 100.0));
    const fc_head_filter pinhole = {NULL, NULL, FC_FILTER_PINHOLE, 0.0};
    fc_forward_options o;
    EXPECT_OK(fc_forward_options_default(&o));
    o.pixel = FC_PIXEL_AVERAGE;
    o.threads = 2;
    fc_forward_options go = o;
    go.order = 4; /* ground truth to ~1e-7: ample against the contrast measured here */
    static double e_pin[NALL], e_flt[NALL], gt[NALL], r_pin[NALL], r_flt[NALL], r_gt[NALL];
    EXPECT_OK(fc_forward_scan(&panel, &geom, &pinhole, &o, e_pin, NALL));
    /* compact duals of linear splines on knots ½ (docs/bases.md §4): S = 0.5, 1, 1, 1.5, 2 */
    const double half[FC_BASIS_COUNT_] = {0.5, 1.0, 1.0, 1.5, 2.0};
    printf("aliasing: stripes of period 0.3 h, %d×%d heads × %d×%d pixels (L2 errors relative to ‖L̃‖)\n", NX, NY, W, H);
    printf("%-9s | coefficients: filtered   pinhole   ratio | reconstructed: filtered   pinhole   ratio  (samples)\n",
           "basis");
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        const fc_basis_kind kind = (fc_basis_kind)b;
        fc_dual_spec spec = {
            .kind = FC_DUAL_COMPACT, .half_width = half[b], .gen_degree = 1, .refine = 2, .objective = FC_DUAL_MIN_L2};
        static fc_filter1d dual;
        EXPECT_OK(fc_dual_design(kind, &spec, &dual, NULL));
        const fc_head_filter filt = {&dual, NULL, FC_FILTER_DUAL, 0.0};
        EXPECT_OK(fc_forward_scan(&panel, &geom, &filt, &o, e_flt, NALL));
        EXPECT_OK(fc_ground_truth_scan(&panel, &geom, &filt, FC_GT_EXACT, &go, gt, NALL));
        const double cf = rel_l2(e_flt, gt, NALL), cp = rel_l2(e_pin, gt, NALL);
        const int v1 = reconstruct(kind, &spec, e_flt, r_flt), v2 = reconstruct(kind, &spec, e_pin, r_pin);
        const int v3 = reconstruct(kind, &spec, gt, r_gt);
        const double rf = rel_l2(r_flt, r_gt, NALL), rp = rel_l2(r_pin, r_gt, NALL);
        /* the reconstruction is float32: a filtered error below ~1e-7 is its rounding, the ratio then a lower bound */
        const double rf_floor = fmax(rf, 1e-7);
        printf("%-9s |               %.2e  %.2e  %.0e |                %.2e  %.2e %s%.0e  (%d)\n", fc_basis_name(kind),
               cf, cp, cp / cf, rf, rp, rf < 1e-7 ? ">" : " ", rp / rf_floor, v3);
        EXPECT(v1 == v3 && v2 == v3 && v3 >= 10); /* interior heads × pixels whose neighbours exist */
        EXPECT(cp >= 10.0 * cf);
        EXPECT(rp >= 10.0 * rf_floor);
        EXPECT(cp > 0.05); /* the stripes really alias: the pinhole error is not small in absolute terms */
    }
    TEST_DONE();
}
