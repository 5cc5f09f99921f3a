/* Forward model against closed forms: the geometric term, Lambertian disks and rectangles, a cosⁿ LED, textured
 * panels, a sampled light field (all through an open aperture), point sources behind box and hat filters;
 * source fluxes; bad input.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "forward_ref.h"
#include "optics/source_internal.h"

static const fc_scan_geometry geom = {.h = 4.0,
                                      .d = 30.0,
                                      .x0 = -4.0,
                                      .y0 = 0.0,
                                      .nx = 3,
                                      .ny = 1,
                                      .pitch_x = 0.25,
                                      .pitch_y = 0.25,
                                      .width = 16,
                                      .height = 12};
static fc_filter1d open_profile, box_profile, hat_profile;

/* Documented bounds (docs/forward-model.md §7): relative error of one irradiance through an open aperture. */
#define BOUND_ORDER6  1e-6
#define BOUND_ORDER10 1e-10

static fc_forward_options opts(int order)
{
    fc_forward_options o;
    (void)fc_forward_options_default(&o);
    o.order = order;
    return o;
}

static const fc_head_filter open_filter = {&open_profile, NULL, FC_FILTER_TRANSMISSION, 1.0};

/* Irradiance at sensor point (s, t) of head 1 (filter centred at x = 0, y = 0). */
static double irr(const fc_source *src, const fc_head_filter *f, int order, double s, double t)
{
    const fc_forward_options o = opts(order);
    double e = NAN;
    EXPECT_OK(fc_forward_irradiance_at(src, &geom, 1, 0, f, &o, s, t, &e));
    return e;
}

static double rel(double a, double b)
{
    return fabs(a - b) / fabs(b);
}

static void test_geometric_term(void)
{
    unsigned seed = 7;
    for (int k = 0; k < 100; ++k) {
        seed = seed * 1664525u + 1013904223u;
        const double d = 5.0 + (seed >> 20) % 50, x = (double)((seed >> 8) % 200) - 100.0;
        const double y = (double)((seed >> 3) % 150) - 75.0;
        const double p[3] = {x, y, 0.0}, q[3] = {0.3 * y, -0.2 * x, -d};
        double g4, g2;
        EXPECT_OK(fc_geometric_term(p, q, &g4, &g2));
        const double a = (q[0] - p[0]) / d, b = (q[1] - p[1]) / d, c = 1.0 / (1.0 + a * a + b * b);
        EXPECT(rel(g4, g2) < 1e-14);
        EXPECT(rel(g4, c * c / (d * d)) < 1e-14);
    }
}

static void test_disk(void)
{
    const double r = 8.0, M = 800.0, cx = 3.0, cy = -2.0, cz = 70.0, z = cz + geom.d;
    const fc_pose pose = ref_pose_down(cx, cy, cz, 0.4);
    fc_source disk;
    EXPECT_OK(fc_source_disk(&disk, &pose, r, M));
    EXPECT(rel(irr(&disk, &open_filter, 10, cx, cy), M * r * r / (r * r + z * z)) < BOUND_ORDER10); /* on axis */
    double worst6 = 0.0, worst10 = 0.0;
    for (int k = 0; k < 25; ++k) {
        const double s = -40.0 + 3.3 * k, t = 25.0 - 2.1 * k;
        const double ref = M * ref_disk_factor(r, z, hypot(s - cx, t - cy));
        worst6 = fmax(worst6, rel(irr(&disk, &open_filter, 6, s, t), ref));
        worst10 = fmax(worst10, rel(irr(&disk, &open_filter, 10, s, t), ref));
    }
    printf("disk (open aperture): worst relative error order 6 %.2e, order 10 %.2e\n", worst6, worst10);
    EXPECT(worst6 < BOUND_ORDER6);
    EXPECT(worst10 < BOUND_ORDER10);
}

static void test_rect(void)
{
    const double w = 12.0, hgt = 7.0, M = 600.0, cx = -5.0, cy = 4.0, cz = 50.0, psi = 0.5, z = cz + geom.d;
    const fc_pose pose = ref_pose_down(cx, cy, cz, psi);
    fc_source rect;
    EXPECT_OK(fc_source_rect(&rect, &pose, w, hgt, M));
    double worst6 = 0.0, worst10 = 0.0;
    for (int k = 0; k < 25; ++k) {
        const double s = -30.0 + 2.7 * k, t = -20.0 + 1.9 * k;
        const double dx = cx - s, dy = cy - t; /* centre relative to the element */
        const double da = dx * cos(psi) + dy * sin(psi), db = -dx * sin(psi) + dy * cos(psi);
        const double ref = M * ref_rect_factor(da - w / 2, da + w / 2, db - hgt / 2, db + hgt / 2, z);
        worst6 = fmax(worst6, rel(irr(&rect, &open_filter, 6, s, t), ref));
        worst10 = fmax(worst10, rel(irr(&rect, &open_filter, 10, s, t), ref));
    }
    printf("rectangle (open aperture, rotated): worst relative error order 6 %.2e, order 10 %.2e\n", worst6, worst10);
    EXPECT(worst6 < BOUND_ORDER6);
    EXPECT(worst10 < BOUND_ORDER10);
}

static void test_led(void)
{
    const double r = 3.0, n = 5.0, i0 = 2.0, cz = 40.0;
    const fc_pose pose = ref_pose_down(0.0, 0.0, cz, 0.0);
    fc_source led;
    EXPECT_OK(fc_source_led(&led, &pose, r, n, i0));
    const double l0 = i0 / (REF_PI * r * r * 1e-6);
    EXPECT(rel(irr(&led, &open_filter, 10, 0.0, 0.0), ref_led_on_axis(l0, n, r, cz + geom.d)) < BOUND_ORDER10);
    fc_source_flux_info fl;
    EXPECT_OK(fc_source_flux(&led, &fl));
    EXPECT(rel(fl.total_w, 2.0 * REF_PI * i0 / (n + 1.0)) < 1e-14);
    EXPECT(rel(fl.through_s_w, fl.total_w) < 1e-12);
    double i0b;
    EXPECT_OK(fc_led_axial_intensity(fl.total_w, n, &i0b));
    EXPECT(rel(i0b, i0) < 1e-14);
}

/* The LED's radiance from cos θ′ and from cos²θ′ (the integrands' form: no square root when n − 1 is even) against
 * L0·pow(cos θ′, n − 1): even, odd, non-integer and large exponents (pow beyond 32). */
static void test_led_radiance_forms(void)
{
    const fc_pose pose = ref_pose_down(0.0, 0.0, 30.0, 0.0);
    const double exps[] = {1.0, 2.0, 3.0, 4.5, 5.0, 6.0, 17.0, 33.0, 34.0, 40.0};
    const double cosines[] = {1.0, 0.93, 0.5, 0.17};
    for (size_t a = 0; a < sizeof exps / sizeof exps[0]; ++a) {
        fc_source led;
        EXPECT_OK(fc_source_led(&led, &pose, 1.0, exps[a], 1.0));
        for (size_t b = 0; b < sizeof cosines / sizeof cosines[0]; ++b) {
            const double c = cosines[b], ref = led.u.led.l0 * pow(c, exps[a] - 1.0);
            EXPECT(rel(led_radiance(&led, c), ref) < 1e-14);
            EXPECT(rel(led_radiance_sq(&led, c * c), ref) < 1e-14);
        }
    }
}

static void test_panels(void)
{
    const double w = 10.0, hgt = 6.0, cx = 2.0, cy = 1.0, cz = 60.0, psi = 0.3, z = cz + geom.d, scale = 2.0;
    const fc_pose pose = ref_pose_down(cx, cy, cz, psi);
    /* constant texture == Lambertian rectangle of radiance scale·value, for both interpolations */
    const double flat[6] = {1.7, 1.7, 1.7, 1.7, 1.7, 1.7};
    fc_source rect, pn, pl;
    EXPECT_OK(fc_source_rect(&rect, &pose, w, hgt, REF_PI * scale * 1.7));
    EXPECT_OK(fc_source_panel(&pn, &pose, w, hgt, flat, 3, 2, FC_INTERP_NEAREST, scale));
    EXPECT_OK(fc_source_panel(&pl, &pose, w, hgt, flat, 3, 2, FC_INTERP_LINEAR, scale));
    /* a 2 × 2 box texture == the sum of its four quarter rectangles */
    const double tex[4] = {1.0, 3.0, 0.5, 2.0};
    fc_source p4;
    EXPECT_OK(fc_source_panel(&p4, &pose, w, hgt, tex, 2, 2, FC_INTERP_NEAREST, scale));
    double worst = 0.0;
    for (int k = 0; k < 12; ++k) {
        const double s = -20.0 + 3.1 * k, t = 12.0 - 2.3 * k;
        const double e_rect = irr(&rect, &open_filter, 8, s, t);
        EXPECT(rel(irr(&pn, &open_filter, 8, s, t), e_rect) < 1e-12);
        EXPECT(rel(irr(&pl, &open_filter, 8, s, t), e_rect) < 1e-12);
        const double dx = cx - s, dy = cy - t;
        const double da = dx * cos(psi) + dy * sin(psi), db = -dx * sin(psi) + dy * cos(psi);
        double ref = 0.0;
        for (int q = 0; q < 4; ++q) { /* texel (i, j): α ∈ [−w/2 + i·w/2, …], β likewise */
            const int i = q & 1, j = q >> 1;
            const double a0 = da - w / 2 + i * w / 2, b0 = db - hgt / 2 + j * hgt / 2;
            ref += REF_PI * scale * tex[q] * ref_rect_factor(a0, a0 + w / 2, b0, b0 + hgt / 2, z);
        }
        worst = fmax(worst, rel(irr(&p4, &open_filter, 8, s, t), ref));
    }
    printf("2x2 panel vs four rectangles: worst relative error %.2e\n", worst);
    EXPECT(worst < 1e-9);
}

static void test_lightfield(void)
{
    /* one cell: L0 on x ∈ [−1, 5], y ∈ [−3, 1] and all slopes |a|, |b| ≤ 5 — a Lambertian window on S itself */
    const double l0 = 50.0, data[1] = {l0};
    const int32_t n[4] = {1, 1, 1, 1};
    const double origin[4] = {2.0, -1.0, 0.0, 0.0}, step[4] = {6.0, 4.0, 10.0, 10.0};
    for (int interp = 0; interp < 2; ++interp) {
        fc_source lf;
        EXPECT_OK(fc_source_lightfield(&lf, data, n, origin, step, (fc_interp)interp));
        for (int k = 0; k < 8; ++k) {
            const double s = -1.5 + 0.4 * k, t = 1.0 - 0.3 * k;
            const double ref = l0 * REF_PI * ref_rect_factor(-1.0 - s, 5.0 - s, -3.0 - t, 1.0 - t, geom.d);
            EXPECT(rel(irr(&lf, &open_filter, 8, s, t), ref) < 1e-11);
        }
        fc_source_flux_info fl;
        EXPECT_OK(fc_source_flux(&lf, &fl));
        const double ref_flux = l0 * 6.0 * 4.0 * REF_PI * ref_rect_factor(-5.0, 5.0, -5.0, 5.0, 1.0) * 1e-6;
        EXPECT(rel(fl.total_w, ref_flux) < 1e-9);
    }
}

/* Point source: E = T(crossing)·I·cos³θ/D² with D = p_z + d (inverse square × cos³), exactly. */
static void test_point(void)
{
    const double p[3] = {1.3, -0.7, 45.0}, I = 3.0, D = p[2] + geom.d;
    fc_source pt;
    EXPECT_OK(fc_source_point(&pt, p, I));
    const fc_head_filter box = {&box_profile, NULL, FC_FILTER_DUAL, 0.0};
    const fc_head_filter hat = {&hat_profile, NULL, FC_FILTER_TRANSMISSION, 1.0};
    int inside = 0, outside = 0;
    for (int k = 0; k < 60; ++k) {
        const double s = -9.0 + 0.31 * k, t = 7.0 - 0.23 * k;
        const double dx = s - p[0], dy = t - p[1], r = sqrt(dx * dx + dy * dy + D * D), c = D / r;
        const double law = I * c * c * c / (D * D) * 1e6; /* W/sr / mm² → W/m² */
        const double xs = p[0] + dx * p[2] / D, ys = p[1] + dy * p[2] / D;
        const int in = fabs(xs) < 2.0 && fabs(ys) < 2.0;
        inside += in, outside += !in;
        EXPECT_NEAR(irr(&pt, &box, 2, s, t), in ? law / 16.0 : 0.0, 1e-13 * law);
        const double tri = fmax(0.0, 1.0 - fabs(xs) / 4.0) * fmax(0.0, 1.0 - fabs(ys) / 4.0);
        EXPECT_NEAR(irr(&pt, &hat, 2, s, t), tri * law, 1e-13 * law);
    }
    EXPECT(inside > 5 && outside > 5);
    /* pixel average across the shadow edge of the box: only the lit part counts */
    fc_forward_options o = opts(8);
    o.pixel = FC_PIXEL_AVERAGE;
    static double img[16 * 12];
    fc_scan_geometry g = geom;
    g.pitch_x = g.pitch_y = 1.7; /* coarse pixels so that some straddle the shadow edges */
    EXPECT_OK(fc_forward_image(&pt, &g, 1, 0, &box, &o, img, 16 * 12));
    double xg[20], wg[20];
    EXPECT_OK(fc_gauss_legendre(20, xg, wg));
    int straddle = 0;
    for (int j = 0; j < 12; ++j) {
        for (int i = 0; i < 16; ++i) {
            double s0 = (i - 8) * 1.7, s1 = s0 + 1.7, t0 = (j - 6) * 1.7, t1 = t0 + 1.7;
            /* lit part: sensor images of the box edges x = ±2 (s = (x − p)·D/p_z + p) */
            const double sl = (-2.0 - p[0]) * D / p[2] + p[0], sh = (2.0 - p[0]) * D / p[2] + p[0];
            const double tl = (-2.0 - p[1]) * D / p[2] + p[1], th = (2.0 - p[1]) * D / p[2] + p[1];
            const double a0 = fmax(s0, sl), a1 = fmin(s1, sh), b0 = fmax(t0, tl), b1 = fmin(t1, th);
            double ref = 0.0;
            if (a0 < a1 && b0 < b1) {
                for (int u = 0; u < 20; ++u) {
                    for (int v = 0; v < 20; ++v) {
                        const double s = 0.5 * (a0 + a1 + (a1 - a0) * xg[u]), t = 0.5 * (b0 + b1 + (b1 - b0) * xg[v]);
                        const double dx = s - p[0], dy = t - p[1], r = sqrt(dx * dx + dy * dy + D * D);
                        ref += 0.25 * (a1 - a0) * (b1 - b0) * wg[u] * wg[v] * I * pow(D / r, 3) / (D * D) * 1e6 / 16.0;
                    }
                }
            }
            ref /= 1.7 * 1.7;
            straddle += ref > 0.0 && (a1 - a0) * (b1 - b0) < 1.7 * 1.7 * 0.99;
            EXPECT_NEAR(img[j * 16 + i], ref, 1e-12 * 1e6 * I / (D * D));
        }
    }
    EXPECT(straddle > 4);
}

static void test_flux_models(void)
{
    const double pos[3] = {0.0, 0.0, 10.0};
    fc_source pt;
    fc_source_flux_info f;
    EXPECT_OK(fc_source_point(&pt, pos, 2.0));
    EXPECT_OK(fc_source_flux(&pt, &f));
    EXPECT(rel(f.total_w, 8.0 * REF_PI) < 1e-15 && rel(f.through_s_w, 4.0 * REF_PI) < 1e-15);
    /* Lambertian disk tilted by 60°: (1 + cos 60°)/2 of its flux goes downward */
    const fc_pose tilt = {{0.0, 0.0, 50.0}, {sin(REF_PI / 3), 0.0, -cos(REF_PI / 3)}, 0.0};
    fc_source disk;
    EXPECT_OK(fc_source_disk(&disk, &tilt, 4.0, 1000.0));
    EXPECT_OK(fc_source_flux(&disk, &f));
    EXPECT(rel(f.total_w, 1000.0 * REF_PI * 16.0 * 1e-6) < 1e-14);
    EXPECT(rel(f.through_s_w, 0.75 * f.total_w) < 1e-14);
    /* tilted LED: the downward share by brute-force integration over the lower hemisphere */
    fc_source led;
    const double n = 3.0;
    EXPECT_OK(fc_source_led(&led, &tilt, 1.0, n, 1.0));
    EXPECT_OK(fc_source_flux(&led, &f));
    double xg[64], wg[64], sum = 0.0;
    EXPECT_OK(fc_gauss_legendre(64, xg, wg));
    for (int a = 0; a < 64; ++a) {
        for (int seg = 0; seg < 8; ++seg) {
            for (int b = 0; b < 64; ++b) {
                const double th = 0.25 * REF_PI * (1.0 + xg[a]), ph = REF_PI / 4.0 * (seg + 0.5 * (1.0 + xg[b]));
                const double d[3] = {sin(th) * cos(ph), sin(th) * sin(ph), -cos(th)};
                const double c = d[0] * sin(REF_PI / 3) - d[2] * cos(REF_PI / 3);
                if (c > 0.0) {
                    sum += 0.25 * REF_PI * REF_PI / 8.0 * wg[a] * wg[b] * pow(c, n) * sin(th);
                }
            }
        }
    }
    EXPECT(rel(f.through_s_w, sum) < 1e-4);
    EXPECT(f.through_s_w < f.total_w);
}

static void test_rays(void)
{
    const fc_pose pose = ref_pose_down(0.0, 0.0, 20.0, 0.0);
    fc_source disk;
    EXPECT_OK(fc_source_disk(&disk, &pose, 5.0, REF_PI * 10.0));
    double l;
    EXPECT_OK(fc_source_radiance(&disk, 1.0, 1.0, 0.1, -0.1, &l)); /* from (1 − 2, 1 + 2, 20): inside */
    EXPECT(l == 10.0);
    EXPECT_OK(fc_source_radiance(&disk, 1.0, 1.0, -0.2, 0.0, &l)); /* from (5, 1, 20): outside */
    EXPECT(l == 0.0);
    const fc_pose up = {{0.0, 0.0, 20.0}, {0.0, 0.0, 1.0}, 0.0};
    fc_source back;
    EXPECT_OK(fc_source_disk(&back, &up, 5.0, 100.0));
    EXPECT_OK(fc_source_radiance(&back, 0.0, 0.0, 0.0, 0.0, &l)); /* facing away from S */
    EXPECT(l == 0.0);
    const double q[3] = {3.0, 4.0, -10.0};
    double ray[4], e;
    const double p[3] = {0.0, 0.0, 30.0};
    fc_source pt;
    EXPECT_OK(fc_source_point(&pt, p, 1.0));
    EXPECT_OK(fc_source_point_ray(&pt, q, ray, &e));
    EXPECT_NEAR(ray[0] + ray[2] * 10.0, 3.0, 1e-12); /* the ray continues to q */
    EXPECT_NEAR(ray[0] - ray[2] * 30.0, 0.0, 1e-12); /* and comes from p */
    EXPECT(rel(e, 40.0 / pow(sqrt(9.0 + 16.0 + 1600.0), 3) * 1e6) < 1e-14);
}

static void test_bad_input(void)
{
    fc_source s;
    const fc_pose low = {{0.0, 0.0, 3.0}, {1.0, 0.0, -1.0}, 0.0}; /* tilted 45°: dips below z = 0 */
    EXPECT(fc_source_disk(&s, &low, 5.0, 1.0) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_source_disk(NULL, &low, 5.0, 1.0) == FC_ERR_NULL_ARGUMENT);
    const fc_pose ok = ref_pose_down(0.0, 0.0, 30.0, 0.0);
    EXPECT(fc_source_rect(&s, &ok, -1.0, 2.0, 1.0) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_source_led(&s, &ok, 1.0, 0.5, 1.0) == FC_ERR_INVALID_ARGUMENT);
    const double bad_tex[2] = {1.0, NAN};
    EXPECT(fc_source_panel(&s, &ok, 1.0, 1.0, bad_tex, 2, 1, FC_INTERP_LINEAR, 1.0) == FC_ERR_INVALID_ARGUMENT);
    const double neg[1] = {-1.0};
    const int32_t n1[4] = {1, 1, 1, 1};
    const double o4[4] = {0, 0, 0, 0}, s4[4] = {1, 1, 1, 1}, z4[4] = {1, 0, 1, 1};
    EXPECT(fc_source_lightfield(&s, neg, n1, o4, s4, FC_INTERP_NEAREST) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_source_lightfield(&s, o4, n1, o4, z4, FC_INTERP_NEAREST) == FC_ERR_INVALID_ARGUMENT);
    fc_source disk;
    EXPECT_OK(fc_source_disk(&disk, &ok, 2.0, 1.0));
    /* sums nested deeper than FC_SOURCE_MAX_DEPTH are rejected */
    fc_source chain[FC_SOURCE_MAX_DEPTH + 1];
    const fc_source *prev = &disk;
    fc_result last = FC_OK;
    for (int k = 0; k <= FC_SOURCE_MAX_DEPTH; ++k) {
        const fc_source *parts[1] = {prev};
        last = fc_source_sum(&chain[k], parts, NULL, 1);
        if (last != FC_OK) {
            break;
        }
        prev = &chain[k];
    }
    EXPECT(last == FC_ERR_INVALID_ARGUMENT);
    fc_forward_options o = opts(6);
    double img[16 * 12], e;
    EXPECT(fc_forward_image(&disk, &geom, 1, 0, &open_filter, &o, img, 10) == FC_ERR_CAPACITY);
    EXPECT(fc_forward_image(&disk, &geom, 3, 0, &open_filter, &o, img, 16 * 12) == FC_ERR_INVALID_ARGUMENT);
    const fc_head_filter too_bright = {&box_profile, NULL, FC_FILTER_TRANSMISSION, 2.0};
    EXPECT(fc_forward_image(&disk, &geom, 1, 0, &too_bright, &o, img, 16 * 12) == FC_ERR_INVALID_ARGUMENT);
    o.order = 0;
    EXPECT(fc_forward_image(&disk, &geom, 1, 0, &open_filter, &o, img, 16 * 12) == FC_ERR_INVALID_ARGUMENT);
    o = opts(6);
    fc_scan_geometry g = geom;
    g.d = -1.0;
    EXPECT(fc_forward_image(&disk, &g, 1, 0, &open_filter, &o, img, 16 * 12) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_forward_irradiance_at(&disk, &geom, 1, 0, &open_filter, &o, NAN, 0.0, &e) == FC_ERR_INVALID_ARGUMENT);
    /* a point source behind a pinhole is a delta: no centre samples; its average lands in exactly one pixel */
    const double p[3] = {0.4, -0.3, 20.0};
    fc_source pt;
    EXPECT_OK(fc_source_point(&pt, p, 1.0));
    const fc_head_filter pin = {NULL, NULL, FC_FILTER_PINHOLE, 0.0};
    EXPECT(fc_forward_image(&pt, &geom, 1, 0, &pin, &o, img, 16 * 12) == FC_ERR_UNSUPPORTED);
    o.pixel = FC_PIXEL_AVERAGE;
    EXPECT_OK(fc_forward_image(&pt, &geom, 1, 0, &pin, &o, img, 16 * 12));
    int lit = 0;
    double total = 0.0;
    for (int k = 0; k < 16 * 12; ++k) {
        lit += img[k] != 0.0, total += img[k];
    }
    const double r2 = 0.16 + 0.09 + 400.0;
    EXPECT(lit == 1);
    EXPECT(rel(total * 0.25 * 0.25, 20.0 / pow(r2, 1.5) * 1e6) < 1e-13); /* ∫E dA = E on S at the pinhole */
}

int main(void)
{
    EXPECT_OK(fc_filter_open(500.0, &open_profile));
    EXPECT_OK(fc_basis_filter(FC_BASIS_BOX, &box_profile));
    EXPECT_OK(fc_basis_filter(FC_BASIS_HAT, &hat_profile));
    test_geometric_term();
    test_disk();
    test_rect();
    test_led();
    test_led_radiance_forms();
    test_panels();
    test_lightfield();
    test_point();
    test_flux_models();
    test_rays();
    test_bad_input();
    TEST_DONE();
}
