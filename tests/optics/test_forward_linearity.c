/* Test (4) of issue 5: the forward model is linear in the source (sums, weights, scaled emitters), and the flux
 * through the filters is preserved — the sensor collects exactly the flux that crosses the aperture on S.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "forward_ref.h"

/* Solid angle of the rectangle [0, x] × [0, y] (signed) seen from height z above its corner. */
static double corner_solid_angle(double x, double y, double z)
{
    return atan(x * y / (z * sqrt(x * x + y * y + z * z)));
}

/* Solid angle of [x0, x1] × [y0, y1] on S seen from the point p (coordinates relative to p's foot). */
static double rect_solid_angle(double x0, double x1, double y0, double y1, const double p[3])
{
    x0 -= p[0], x1 -= p[0], y0 -= p[1], y1 -= p[1];
    return corner_solid_angle(x1, y1, p[2]) - corner_solid_angle(x0, y1, p[2]) - corner_solid_angle(x1, y0, p[2]) +
           corner_solid_angle(x0, y0, p[2]);
}

static double max_abs(const double *v, size_t n)
{
    double m = 0.0;
    for (size_t i = 0; i < n; ++i) {
        m = fmax(m, fabs(v[i]));
    }
    return m;
}

static void test_linearity(void)
{
    const fc_scan_geometry g = {.h = 3.0,
                                .d = 20.0,
                                .x0 = -3.0,
                                .y0 = 0.0,
                                .nx = 3,
                                .ny = 1,
                                .pitch_x = 0.5,
                                .pitch_y = 0.5,
                                .width = 12,
                                .height = 10};
    static fc_filter1d dual;
    fc_dual_spec spec;
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_BELL, &spec));
    EXPECT_OK(fc_dual_design(FC_BASIS_BELL, &spec, &dual, NULL));
    const fc_head_filter f = {&dual, NULL, FC_FILTER_DUAL, 0.0};
    const fc_pose tilt = {{1.0, -0.5, 30.0}, {0.2, 0.1, -1.0}, 0.4};
    const fc_pose down = ref_pose_down(-1.0, 0.8, 25.0, 0.0);
    static const double tex[4] = {1.0, 3.0, 2.0, 0.5};
    static double lfd[2 * 2 * 3 * 3];
    for (int k = 0; k < 36; ++k) {
        lfd[k] = 10.0 + 5.0 * cos(0.9 * k);
    }
    const int32_t n[4] = {2, 2, 3, 3};
    const double origin[4] = {-1.0, -1.0, -0.1, -0.1}, step[4] = {2.0, 2.0, 0.1, 0.1};
    const double p[3] = {0.3, 0.2, 15.0};
    fc_source s[4], sum, scaled, inner, nested;
    EXPECT_OK(fc_source_disk(&s[0], &tilt, 3.0, 500.0));
    EXPECT_OK(fc_source_panel(&s[1], &down, 5.0, 4.0, tex, 2, 2, FC_INTERP_LINEAR, 40.0));
    EXPECT_OK(fc_source_point(&s[2], p, 0.02));
    EXPECT_OK(fc_source_lightfield(&s[3], lfd, n, origin, step, FC_INTERP_NEAREST));
    const fc_source *parts[4] = {&s[0], &s[1], &s[2], &s[3]};
    const double w[4] = {2.0, -0.7, 1.5, 1.0};
    EXPECT_OK(fc_source_sum(&sum, parts, w, 4));
    /* the same sum nested: (2·s0 − 0.7·s1) + (1.5·s2 + s3) */
    const fc_source *pa[2] = {&s[0], &s[1]}, *pb[2] = {&s[2], &s[3]};
    fc_source half_a, half_b;
    EXPECT_OK(fc_source_sum(&half_a, pa, w, 2));
    EXPECT_OK(fc_source_sum(&half_b, pb, w + 2, 2));
    const fc_source *halves[2] = {&half_a, &half_b};
    EXPECT_OK(fc_source_sum(&nested, halves, NULL, 2));
    EXPECT_OK(fc_source_disk(&scaled, &tilt, 3.0, 3.0 * 500.0)); /* exitance × 3 */
    const fc_source *one[1] = {&s[0]};
    const double three[1] = {3.0};
    EXPECT_OK(fc_source_sum(&inner, one, three, 1));
    const size_t np = (size_t)g.width * g.height;
    static double e[6][12 * 10], es[12 * 10], en[12 * 10], e3[12 * 10], ew[12 * 10];
    for (int mode = 0; mode < 2; ++mode) {
        fc_forward_options o;
        EXPECT_OK(fc_forward_options_default(&o));
        o.pixel = mode ? FC_PIXEL_AVERAGE : FC_PIXEL_CENTRE;
        for (int k = 0; k < 4; ++k) {
            EXPECT_OK(fc_forward_image(&s[k], &g, 1, 0, &f, &o, e[k], np));
        }
        EXPECT_OK(fc_forward_image(&sum, &g, 1, 0, &f, &o, es, np));
        EXPECT_OK(fc_forward_image(&nested, &g, 1, 0, &f, &o, en, np));
        EXPECT_OK(fc_forward_image(&scaled, &g, 1, 0, &f, &o, e3, np));
        EXPECT_OK(fc_forward_image(&inner, &g, 1, 0, &f, &o, ew, np));
        double lin = 0.0, nest = 0.0, sc = 0.0;
        for (size_t i = 0; i < np; ++i) {
            double want = 0.0;
            for (int k = 0; k < 4; ++k) {
                want += w[k] * e[k][i];
            }
            lin = fmax(lin, fabs(es[i] - want));
            nest = fmax(nest, fabs(en[i] - want));
            sc = fmax(sc, fmax(fabs(e3[i] - 3.0 * e[0][i]), fabs(ew[i] - 3.0 * e[0][i])));
        }
        const double ref = max_abs(es, np), ref0 = max_abs(e[0], np);
        printf("linearity (%s): |E(Σ wᵢSᵢ) − Σ wᵢE(Sᵢ)| %.1e, nested %.1e, scaling %.1e (relative)\n",
               mode ? "pixel average" : "pixel centre", lin / ref, nest / ref, sc / ref0);
        EXPECT(ref > 0.0 && ref0 > 0.0);
        EXPECT(lin <= 1e-13 * ref && nest <= 1e-13 * ref && sc <= 1e-13 * ref0);
    }
}

/* Flux (W) collected by the whole sensor of head (m, n): Σ pixel average × pixel area. */
static double collected(const fc_source *src, const fc_scan_geometry *g, int m, int n, const fc_head_filter *f,
                        const fc_forward_options *o, double *img)
{
    const size_t np = (size_t)g->width * g->height;
    EXPECT_OK(fc_forward_image(src, g, m, n, f, o, img, np));
    double sum = 0.0;
    for (size_t i = 0; i < np; ++i) {
        sum += img[i];
    }
    return sum * g->pitch_x * g->pitch_y * 1e-6;
}

static void test_flux(void)
{
    /* 3 × 3 heads with box films (T = 1 on their h × h square) tile the square [−6, 6]² of S; each sensor (20 mm)
     * catches every ray through its film */
    const fc_scan_geometry g = {.h = 4.0,
                                .d = 10.0,
                                .x0 = -4.0,
                                .y0 = -4.0,
                                .nx = 3,
                                .ny = 3,
                                .pitch_x = 0.5,
                                .pitch_y = 0.5,
                                .width = 40,
                                .height = 40};
    static fc_filter1d box;
    EXPECT_OK(fc_basis_filter(FC_BASIS_BOX, &box));
    const fc_head_filter film = {&box, NULL, FC_FILTER_TRANSMISSION, 1.0};
    fc_forward_options o;
    EXPECT_OK(fc_forward_options_default(&o));
    o.pixel = FC_PIXEL_AVERAGE;
    o.sub_order = 4;
    o.threads = 2;
    double *img = malloc(sizeof(double) * 40 * 40);
    EXPECT(img != NULL);
    if (!img) {
        return;
    }
    /* point source: the flux through the tiled square is I·Ω(square), exactly */
    const double p[3] = {1.0, -2.0, 30.0}, I = 0.5;
    fc_source pt;
    EXPECT_OK(fc_source_point(&pt, p, I));
    double total = 0.0;
    for (int m = 0; m < 3; ++m) {
        for (int n = 0; n < 3; ++n) {
            total += collected(&pt, &g, m, n, &film, &o, img);
        }
    }
    const double want = I * rect_solid_angle(-6.0, 6.0, -6.0, 6.0, p);
    printf("flux, point source through 3×3 box films: collected %.12g W, I·Ω %.12g W, rel %.1e\n", total, want,
           fabs(total - want) / want);
    EXPECT(fabs(total - want) <= 1e-12 * want);
    /* Lambertian disk through one film: the flux through the film, ∫ E_S dA on S from the closed form */
    const double r = 3.0, M = 1000.0, cz = 20.0;
    const fc_pose pose = ref_pose_down(0.5, 1.0, cz, 0.0);
    fc_source disk;
    EXPECT_OK(fc_source_disk(&disk, &pose, r, M));
    const double got = collected(&disk, &g, 1, 1, &film, &o, img);
    double xg[32], wg[32], ref = 0.0;
    EXPECT_OK(fc_gauss_legendre(32, xg, wg));
    for (int i = 0; i < 32; ++i) {
        for (int j = 0; j < 32; ++j) {
            ref += 4.0 * wg[i] * wg[j] * M * ref_disk_factor(r, cz, hypot(2.0 * xg[i] - 0.5, 2.0 * xg[j] - 1.0));
        }
    }
    ref *= 1e-6;
    printf("flux, disk through a 4 mm box film: collected %.12g W, ∫E_S dA %.12g W, rel %.1e\n", got, ref,
           fabs(got - ref) / ref);
    EXPECT(fabs(got - ref) <= 1e-5 * ref); /* plain pixel rule across the penumbra: docs/forward-model.md §7 */
    /* a light field whose (x, y) box lies inside an open aperture: all of its flux (the source model) arrives */
    static double lfd[3 * 3 * 4 * 4];
    for (int k = 0; k < 144; ++k) {
        lfd[k] = 20.0 + 10.0 * sin(0.37 * k);
    }
    const int32_t n[4] = {3, 3, 4, 4};
    const double origin[4] = {-2.0, -2.0, -0.3, -0.3}, step[4] = {2.0, 2.0, 0.2, 0.2};
    static fc_filter1d wide;
    EXPECT_OK(fc_filter_open(2.0, &wide)); /* 16 mm: covers x, y ∈ [−3, 3] */
    const fc_head_filter open = {&wide, NULL, FC_FILTER_TRANSMISSION, 1.0};
    for (int interp = 0; interp < 2; ++interp) {
        fc_source lf;
        EXPECT_OK(fc_source_lightfield(&lf, lfd, n, origin, step, (fc_interp)interp));
        fc_source_flux_info fl;
        EXPECT_OK(fc_source_flux(&lf, &fl));
        const double lgot = collected(&lf, &g, 1, 1, &open, &o, img);
        printf("flux, light field (%s) through an open aperture: collected %.12g W, model %.12g W, rel %.1e\n",
               interp ? "quadrilinear" : "nearest", lgot, fl.through_s_w, fabs(lgot - fl.through_s_w) / fl.through_s_w);
        EXPECT(fabs(lgot - fl.through_s_w) <= 1e-6 * fl.through_s_w);
    }
    free(img);
}

int main(void)
{
    test_linearity();
    test_flux();
    TEST_DONE();
}
