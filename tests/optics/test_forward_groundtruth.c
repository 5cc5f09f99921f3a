/* The forward model's pixel averages against the independently computed ground truth L̃ (exact mode), for every
 * source kind (parallel, tilted, rotated), several dual filters, and sums; the approximate-mode ground truth
 * against a closed form and the Section-3.4 bound.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>

#include "check.h"
#include "forward_ref.h"

#define W 6
#define H 5

/* Pixels of 0.8 mm: several straddle the penumbrae of the filter edges. */
static const fc_scan_geometry geom = {.h = 3.0,
                                      .d = 25.0,
                                      .x0 = -3.0,
                                      .y0 = -3.0,
                                      .nx = 3,
                                      .ny = 3,
                                      .pitch_x = 0.8,
                                      .pitch_y = 0.8,
                                      .width = W,
                                      .height = H};

/* Documented accuracy of pixel averages relative to the image maximum (docs/forward-model.md §7): the plain
 * sub-pixel rule (sub_order 4) and the adaptive one (tol 1e-7). */
#define BOUND_PLAIN    5e-3
#define BOUND_ADAPTIVE 5e-6

/* Largest |forward − ground truth| over the image of head (1, 1), relative to the largest |ground truth|. */
static double compare(const fc_source *src, const fc_head_filter *f, double tol)
{
    fc_forward_options fo, go;
    EXPECT_OK(fc_forward_options_default(&fo));
    fo.pixel = FC_PIXEL_AVERAGE;
    fo.sub_order = 4;
    fo.tol = tol;
    fo.max_depth = 6;
    fo.threads = 2;
    EXPECT_OK(fc_forward_options_default(&go));
    go.order = 8;
    go.threads = 2;
    double e[W * H], l[W * H];
    EXPECT_OK(fc_forward_image(src, &geom, 1, 1, f, &fo, e, W * H));
    EXPECT_OK(fc_ground_truth_image(src, &geom, 1, 1, f, FC_GT_EXACT, &go, l, W * H));
    double scale = 0.0, diff = 0.0;
    for (int k = 0; k < W * H; ++k) {
        scale = fmax(scale, fabs(l[k])), diff = fmax(diff, fabs(e[k] - l[k]));
    }
    EXPECT(scale > 0.0);
    return diff / scale;
}

static void test_sources(const fc_head_filter *f, const char *name, int adaptive)
{
    printf("filter %s:\n", name);
    fc_source s[10];
    const fc_pose down = ref_pose_down(0.5, -0.8, 40.0, 0.2);
    const fc_pose tilt = {{-1.0, 0.6, 35.0}, {0.3, -0.2, -1.0}, 0.7};
    EXPECT_OK(fc_source_disk(&s[0], &down, 4.0, 900.0));
    EXPECT_OK(fc_source_disk(&s[1], &tilt, 3.0, 700.0));
    EXPECT_OK(fc_source_rect(&s[2], &tilt, 6.0, 3.5, 500.0));
    EXPECT_OK(fc_source_led(&s[3], &tilt, 2.5, 4.0, 0.02));
    static const double stripes[8] = {1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0};
    const fc_pose aligned = ref_pose_down(0.3, 0.1, 30.0, 0.0);
    EXPECT_OK(fc_source_panel(&s[4], &aligned, 8.0, 6.0, stripes, 8, 1, FC_INTERP_NEAREST, 200.0));
    static const double tex[6] = {1.0, 2.0, 0.5, 3.0, 1.5, 0.2};
    EXPECT_OK(fc_source_panel(&s[5], &down, 7.0, 5.0, tex, 3, 2, FC_INTERP_LINEAR, 150.0));
    static double lfd[3 * 2 * 4 * 3];
    for (int k = 0; k < 3 * 2 * 4 * 3; ++k) {
        lfd[k] = 100.0 + 40.0 * sin(1.7 * k);
    }
    const int32_t n[4] = {3, 2, 3, 4};
    const double origin[4] = {-2.0, -1.0, -0.1, -0.15}, step[4] = {2.0, 2.5, 0.1, 0.1};
    EXPECT_OK(fc_source_lightfield(&s[6], lfd, n, origin, step, FC_INTERP_LINEAR));
    const double p[3] = {0.7, -0.4, 20.0};
    EXPECT_OK(fc_source_point(&s[7], p, 0.01));
    const fc_source *parts[3] = {&s[0], &s[3], &s[7]};
    const double wts[3] = {1.0, -0.5, 2.0};
    EXPECT_OK(fc_source_sum(&s[8], parts, wts, 3));
    const char *names[9] = {"disk, parallel",
                            "disk, tilted",
                            "rectangle, tilted + rotated",
                            "LED n=4, tilted",
                            "panel, nearest stripes",
                            "panel, bilinear, rotated",
                            "light field, quadrilinear",
                            "point",
                            "sum disk − ½LED + 2·point"};
    for (int k = 0; k < 9; ++k) {
        const double plain = compare(&s[k], f, 0.0);
        const double adapt = adaptive && (k == 1 || k == 8) ? compare(&s[k], f, 1e-7) : NAN;
        printf("  %-30s max|E − L̃|/max|L̃|: plain %.2e, adaptive %.2e\n", names[k], plain, adapt);
        EXPECT(plain < BOUND_PLAIN);
        EXPECT(isnan(adapt) || adapt < BOUND_ADAPTIVE);
    }
}

/* Approximate-mode ground truth of a light field that depends on x only: L_mnkl = ∫Φ′_m(x)L(x)dx·∫Φ′_n(y)dy. */
static void test_approx_closed_form(const fc_head_filter *f, const fc_filter1d *dual)
{
    static double lfd[5];
    const double vals[5] = {1.0, 4.0, 2.0, 0.5, 3.0};
    for (int k = 0; k < 5; ++k) {
        lfd[k] = vals[k];
    }
    const int32_t n[4] = {5, 1, 1, 1};
    const double origin[4] = {-4.0, 0.0, 0.0, 0.0}, step[4] = {2.0, 400.0, 40.0, 40.0};
    fc_source lf;
    EXPECT_OK(fc_source_lightfield(&lf, lfd, n, origin, step, FC_INTERP_NEAREST));
    fc_forward_options o;
    EXPECT_OK(fc_forward_options_default(&o));
    double l[W * H];
    EXPECT_OK(fc_ground_truth_image(&lf, &geom, 1, 1, f, FC_GT_APPROX, &o, l, W * H));
    /* ∫Φ′_m(x)L(x)dx, head m = 1 at x = 0: Gauss–Legendre between the cell edges and the filter knots */
    double br[FC_FILTER_MAX_PIECES + 8];
    int nb = 0;
    for (int32_t p = 0; p <= dual->npieces; ++p) {
        const double x = geom.h * (dual->x0 + p * dual->step);
        if (x > -5.0 && x < 5.0) {
            br[nb++] = x;
        }
    }
    for (int k = 0; k <= 5; ++k) {
        br[nb++] = -5.0 + 2.0 * k;
    }
    for (int a = 1; a < nb; ++a) { /* insertion sort */
        for (int b = a; b > 0 && br[b - 1] > br[b]; --b) {
            const double t = br[b];
            br[b] = br[b - 1], br[b - 1] = t;
        }
    }
    double xg[8], wg[8], ref = 0.0;
    EXPECT_OK(fc_gauss_legendre(8, xg, wg));
    for (int k = 0; k + 1 < nb; ++k) {
        for (int i = 0; i < 8; ++i) {
            const double x = 0.5 * (br[k] + br[k + 1]) + 0.5 * (br[k + 1] - br[k]) * xg[i];
            const int cell = (int)floor((x + 5.0) / 2.0);
            ref += 0.5 * (br[k + 1] - br[k]) * wg[i] * vals[cell] * fc_filter_eval(dual, x / geom.h) / geom.h;
        }
    }
    double worst = 0.0;
    for (int k = 0; k < W * H; ++k) {
        worst = fmax(worst, fabs(l[k] - ref) / fabs(ref));
    }
    printf("approximate-mode ground truth vs closed form: worst relative error %.2e\n", worst);
    EXPECT(worst < 1e-10);
}

int main(void)
{
    static fc_filter1d box, hat_dual, bell_dual;
    EXPECT_OK(fc_basis_filter(FC_BASIS_BOX, &box));
    fc_dual_spec spec;
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_HAT, &spec));
    EXPECT_OK(fc_dual_design(FC_BASIS_HAT, &spec, &hat_dual, NULL));
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_BELL, &spec));
    EXPECT_OK(fc_dual_design(FC_BASIS_BELL, &spec, &bell_dual, NULL));
    const fc_head_filter fb = {&box, NULL, FC_FILTER_DUAL, 0.0};
    const fc_head_filter fh = {&hat_dual, NULL, FC_FILTER_DUAL, 0.0};
    const fc_head_filter fl = {&bell_dual, &box, FC_FILTER_DUAL, 0.0};
    test_sources(&fb, "box", 0);
    test_sources(&fh, "exact dual of the hat", 1);
    test_sources(&fl, "bell dual (x) × box (y)", 0);
    test_approx_closed_form(&fh, &hat_dual);
    TEST_DONE();
}
