/* The interpolated images (fc_forward_options.image_tol > 0, image_interp.c) against the reference: every pixel
 * computed (image_tol = 0) at a higher order, within 1e-4 of the image's largest value, across sources (disk,
 * tilted rectangle, textured panels nearest/linear, LED, point, sums), filters (compact and exact duals, a box film,
 * an open aperture), poses, pixel modes and both ground-truth modes; and the interpolator itself on analytic
 * images: few exact evaluations where smooth, a step found and resolved exactly, thread-count independence.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "filtercam/forward.h"
#include "optics/forward_internal.h"
#include "optics/image_interp.h"

/* ---- the interpolator on analytic images ---- */

typedef struct analytic {
    int kind; /* 0: smooth, 1: smooth plus a step along a slanted line */
    atomic_long calls;
} analytic;

static double analytic_value(const void *ctx, int32_t i, int32_t j)
{
    analytic *a = (analytic *)(uintptr_t)ctx;
    atomic_fetch_add(&a->calls, 1);
    const double x = i / 300.0, y = j / 200.0;
    double v = exp(-((x - 0.4) * (x - 0.4) + (y - 0.6) * (y - 0.6)) * 3.0) + 0.2 * sin(2.0 * x + y);
    if (a->kind == 1 && i + 0.3 * j > 250.0) {
        v += 0.5;
    }
    return v;
}

static void test_interpolator(void)
{
    const int32_t w = 640, h = 480;
    double *ref = malloc(sizeof(double) * (size_t)w * h), *img = malloc(sizeof(double) * (size_t)w * h);
    double *img2 = malloc(sizeof(double) * (size_t)w * h);
    EXPECT(ref && img && img2);
    if (!ref || !img || !img2) {
        return;
    }
    for (int kind = 0; kind < 2; ++kind) {
        analytic a = {.kind = kind};
        atomic_init(&a.calls, 0);
        for (int32_t j = 0; j < h; ++j) {
            for (int32_t i = 0; i < w; ++i) {
                ref[j * w + i] = analytic_value(&a, i, j);
            }
        }
        atomic_store(&a.calls, 0);
        EXPECT_OK(image_interpolated(w, h, analytic_value, NULL, &a, 1e-7, 1000, 1, NULL, img));
        const long calls = atomic_load(&a.calls);
        double err = 0.0, scale = 0.0;
        for (int64_t k = 0; k < (int64_t)w * h; ++k) {
            err = fmax(err, fabs(img[k] - ref[k])), scale = fmax(scale, fabs(ref[k]));
        }
        fprintf(stderr, "interpolator, %s: %ld exact pixels of %d, max error %.2e of max\n",
                kind ? "with a step" : "smooth", calls, w * h, err / scale);
        EXPECT(err <= 1e-6 * scale);
        EXPECT(calls < w * h / (kind ? 10 : 30));
        /* the step's pixels are computed, not interpolated: exact on both sides of the line */
        if (kind == 1) {
            EXPECT(img[100 * w + (int32_t)(250.0 - 30.0) + 1] == ref[100 * w + 221]);
        }
        EXPECT_OK(image_interpolated(w, h, analytic_value, NULL, &a, 1e-7, 1000, 3, NULL, img2));
        EXPECT(memcmp(img, img2, sizeof(double) * (size_t)w * h) == 0);
    }
    /* tolerance 0 and a tiny image: every pixel exact */
    analytic a = {.kind = 0};
    for (int32_t j = 0; j < h; ++j) {
        for (int32_t i = 0; i < w; ++i) {
            ref[j * w + i] = analytic_value(&a, i, j);
        }
    }
    atomic_init(&a.calls, 0);
    EXPECT_OK(image_interpolated(w, h, analytic_value, NULL, &a, 0.0, 1000, 2, NULL, img));
    EXPECT_EQ(atomic_load(&a.calls), (long)w * h);
    EXPECT(memcmp(img, ref, sizeof(double) * (size_t)w * h) == 0);
    EXPECT_EQ(image_interpolated(w, h, analytic_value, NULL, &a, -1.0, 1000, 1, NULL, img), FC_ERR_INVALID_ARGUMENT);
    free(ref), free(img), free(img2);
}

/* The exact average of the smooth analytic image over pixel (i, j) (the pixel spans i ± ½, j ± ½). */
static double analytic_average(const void *ctx, int32_t i, int32_t j)
{
    analytic *a = (analytic *)(uintptr_t)ctx;
    atomic_fetch_add(&a->calls, 1);
    const double k = sqrt(3.0), dx = 0.5 / 300.0, dy = 0.5 / 200.0, x = i / 300.0, y = j / 200.0;
    const double pi = 3.14159265358979323846;
    const double gx = (erf(k * (x + dx - 0.4)) - erf(k * (x - dx - 0.4))) * sqrt(pi) / (2.0 * k) / (2.0 * dx);
    const double gy = (erf(k * (y + dy - 0.6)) - erf(k * (y - dy - 0.6))) * sqrt(pi) / (2.0 * k) / (2.0 * dy);
    return gx * gy + 0.2 * sin(2.0 * x + y) * (sin(2.0 * dx) / (2.0 * dx)) * (sin(dy) / dy);
}

/* Pixel averages through their density: the interpolant's averages match the exact ones, few evaluations. */
static void test_interpolated_averages(void)
{
    const int32_t w = 640, h = 480;
    double *img = malloc(sizeof(double) * (size_t)w * h), *img2 = malloc(sizeof(double) * (size_t)w * h);
    EXPECT(img && img2);
    if (!img || !img2) {
        return;
    }
    analytic a = {.kind = 0};
    atomic_init(&a.calls, 0);
    EXPECT_OK(image_interpolated(w, h, analytic_average, analytic_value, &a, 1e-7, 1000, 1, NULL, img));
    const long calls = atomic_load(&a.calls);
    double err = 0.0, scale = 0.0, shift = 0.0;
    for (int32_t j = 0; j < h; ++j) {
        for (int32_t i = 0; i < w; ++i) {
            const double ref = analytic_average(&a, i, j);
            err = fmax(err, fabs(img[j * w + i] - ref)), scale = fmax(scale, fabs(ref));
            shift = fmax(shift, fabs(analytic_value(&a, i, j) - ref)); /* what a centre sample would miss */
        }
    }
    fprintf(stderr,
            "interpolated pixel averages: %ld evaluations of %d pixels, max error %.2e of max (centre "
            "samples: %.2e)\n",
            calls, w * h, err / scale, shift / scale);
    EXPECT(err <= 1e-6 * scale);
    EXPECT(shift > 1e-6 * scale); /* centre samples would fail the same bound */
    EXPECT(calls < w * h / 30);
    EXPECT_OK(image_interpolated(w, h, analytic_average, analytic_value, &a, 1e-7, 1000, 3, NULL, img2));
    EXPECT(memcmp(img, img2, sizeof(double) * (size_t)w * h) == 0);
    free(img), free(img2);
}

/* A polynomial of degree ≤ 6 per axis, counting the evaluations of each pixel. */
typedef struct counted {
    int32_t w;
    atomic_int *count;
} counted;

static double polynomial_value(const void *ctx, int32_t i, int32_t j)
{
    const counted *c = ctx;
    atomic_fetch_add(&c->count[(int64_t)j * c->w + i], 1);
    const double x = i / 640.0, y = j / 480.0;
    return 1.0 + x * x * x - 0.5 * x * y * y + 0.25 * y * y * y * y * x * x;
}

/* Degree-6 interpolation reproduces such a polynomial, so every top-level cell is accepted, and then no pixel is
 * evaluated twice: neighbouring cells share the pixels of their common lattice line (one grid of values), and the
 * checks lie strictly inside their cells. Evaluating each cell's lattice on its own computed those lines twice. */
static void test_shared_lattice(void)
{
    const int32_t w = 640, h = 480;
    double *img = malloc(sizeof(double) * (size_t)w * h);
    atomic_int *count = malloc(sizeof(atomic_int) * (size_t)w * h);
    EXPECT(img && count);
    if (!img || !count) {
        free(img), free(count);
        return;
    }
    for (int threads = 1; threads <= 2; ++threads) {
        for (int64_t k = 0; k < (int64_t)w * h; ++k) {
            atomic_init(&count[k], 0);
        }
        counted c = {w, count};
        EXPECT_OK(image_interpolated(w, h, polynomial_value, NULL, &c, 1e-9, 1000, threads, NULL, img));
        int most = 0;
        long evaluated = 0;
        double err = 0.0;
        for (int32_t j = 0; j < h; ++j) {
            for (int32_t i = 0; i < w; ++i) {
                const int n = atomic_load(&count[(int64_t)j * w + i]);
                most = n > most ? n : most, evaluated += n > 0;
                err = fmax(err, fabs(img[(int64_t)j * w + i] - polynomial_value(&c, i, j)));
            }
        }
        fprintf(stderr, "shared lattice, %d thread(s): %ld pixels evaluated, at most %d times, max error %.1e\n",
                threads, evaluated, most, err);
        EXPECT(most == 1);
        EXPECT(evaluated > 0 && evaluated < w * h / 100);
        EXPECT(err <= 1e-12);
    }
    free(img), free(count);
}

/* ---- the forward model and ground truth against every pixel computed ---- */

static fc_pose pose(double x, double y, double z, double nx, double ny, double rot)
{
    fc_pose p = {{x, y, z}, {nx, ny, -1.0}, rot};
    return p;
}

static double max_rel_diff(const double *a, const double *b, size_t n)
{
    double err = 0.0, scale = 0.0;
    for (size_t k = 0; k < n; ++k) {
        err = fmax(err, fabs(a[k] - b[k])), scale = fmax(scale, fabs(b[k]));
    }
    return scale > 0.0 ? err / scale : err;
}

typedef struct scene {
    const char *name;
    const fc_source *src;
} scene;

static void compare(const char *what, const scene *sc, const fc_head_filter *f, const fc_scan_geometry *g,
                    fc_pixel_mode pixel, int gt, double *fast, double *ref)
{
    fc_forward_options o, r;
    EXPECT_OK(fc_forward_options_default(&o));
    o.pixel = pixel;
    o.threads = 2;
    r = o;
    r.order = 8;
    r.sub_order = 4;
    r.image_tol = 0.0;
    const size_t n = (size_t)g->width * (size_t)g->height;
    const int32_t m = g->nx / 2, k = g->ny / 2;
    const clock_t c0 = clock();
    if (gt) {
        const fc_gt_mode mode = gt == 1 ? FC_GT_EXACT : FC_GT_APPROX;
        EXPECT_OK(fc_ground_truth_image(sc->src, g, m, k, f, mode, &o, fast, n));
        EXPECT_OK(fc_ground_truth_image(sc->src, g, m, k, f, mode, &r, ref, n));
    } else {
        EXPECT_OK(fc_forward_image(sc->src, g, m, k, f, &o, fast, n));
        EXPECT_OK(fc_forward_image(sc->src, g, m, k, f, &r, ref, n));
    }
    const double e = max_rel_diff(fast, ref, n);
    fprintf(stderr, "%-26s %-22s %-8s %.2e  (%.1f s CPU)\n", sc->name, what,
            gt                          ? (gt == 1 ? "gt exact" : "gt appr")
            : pixel == FC_PIXEL_AVERAGE ? "average"
                                        : "centre",
            e, (double)(clock() - c0) / CLOCKS_PER_SEC);
    EXPECT(e <= 1e-4);
}

static void test_forward(void)
{
    /* a realistic pixel pitch (10 µm) so that the image is smooth on the scale of a cell */
    const fc_scan_geometry g = {.h = 4.0,
                                .d = 25.0,
                                .x0 = -4.0,
                                .y0 = -4.0,
                                .nx = 3,
                                .ny = 3,
                                .pitch_x = 0.015,
                                .pitch_y = 0.018,
                                .width = 40,
                                .height = 30};
    const fc_scan_geometry gs = {.h = 4.0,
                                 .d = 25.0,
                                 .x0 = -4.0,
                                 .y0 = -4.0,
                                 .nx = 3,
                                 .ny = 3,
                                 .pitch_x = 0.02,
                                 .pitch_y = 0.02,
                                 .width = 40,
                                 .height = 30};
    fc_source disk, rect, panel_n, panel_l, led, point, parts_sum;
    double tex[4 * 3];
    for (int k = 0; k < 12; ++k) {
        tex[k] = (k % 3 == 0) ? 1.0 : 0.25 + 0.05 * k;
    }
    fc_pose p_disk = pose(1.0, -2.0, 60.0, 0.0, 0.0, 0.0), p_rect = pose(0.5, 0.0, 45.0, 0.2, 0.1, 0.3);
    fc_pose p_panel = pose(0.0, 0.5, 35.0, 0.0, 0.0, 0.4), p_led = pose(-1.0, 1.0, 30.0, 0.1, 0.0, 0.0);
    EXPECT_OK(fc_source_disk(&disk, &p_disk, 8.0, 1000.0));
    EXPECT_OK(fc_source_rect(&rect, &p_rect, 12.0, 8.0, 500.0));
    EXPECT_OK(fc_source_panel(&panel_n, &p_panel, 12.0, 8.0, tex, 4, 3, FC_INTERP_NEAREST, 100.0));
    EXPECT_OK(fc_source_panel(&panel_l, &p_panel, 12.0, 8.0, tex, 4, 3, FC_INTERP_LINEAR, 100.0));
    EXPECT_OK(fc_source_led(&led, &p_led, 1.5, 5.0, 0.5));
    const double pp[3] = {0.3, -0.2, 40.0};
    EXPECT_OK(fc_source_point(&point, pp, 2.0));
    const fc_source *parts[2] = {&panel_n, &led};
    const double weights[2] = {1.0, 30.0};
    EXPECT_OK(fc_source_sum(&parts_sum, parts, weights, 2));
    const scene scenes[] = {{"disk", &disk},
                            {"tilted rectangle", &rect},
                            {"panel 4x3 nearest, rot.", &panel_n},
                            {"panel 4x3 linear, rot.", &panel_l},
                            {"LED n=5, tilted", &led},
                            {"point", &point},
                            {"sum panel + LED", &parts_sum}};

    fc_filter1d bell_compact, hat_exact, box, open;
    fc_dual_spec spec = {
        .kind = FC_DUAL_COMPACT, .half_width = 1.0, .gen_degree = 1, .refine = 2, .objective = FC_DUAL_MIN_L2};
    EXPECT_OK(fc_dual_design(FC_BASIS_BELL, &spec, &bell_compact, NULL));
    fc_dual_spec es;
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_HAT, &es));
    EXPECT_OK(fc_dual_design(FC_BASIS_HAT, &es, &hat_exact, NULL));
    EXPECT_OK(fc_basis_filter(FC_BASIS_BOX, &box));
    EXPECT_OK(fc_filter_open(3.0, &open));
    const fc_head_filter f_bell = {&bell_compact, NULL, FC_FILTER_DUAL, 1.0};
    const fc_head_filter f_hat = {&hat_exact, NULL, FC_FILTER_DUAL, 1.0};
    const fc_head_filter f_box = {&box, NULL, FC_FILTER_TRANSMISSION, 1.0};
    const fc_head_filter f_open = {&open, NULL, FC_FILTER_TRANSMISSION, 1.0};

    const size_t n = (size_t)g.width * (size_t)g.height;
    double *fast = malloc(sizeof(double) * n), *ref = malloc(sizeof(double) * n);
    EXPECT(fast && ref);
    if (!fast || !ref) {
        return;
    }
    for (size_t s = 0; s < sizeof scenes / sizeof scenes[0]; ++s) {
        compare("bell compact dual", &scenes[s], &f_bell, &g, s == 1 || s == 5 ? FC_PIXEL_AVERAGE : FC_PIXEL_CENTRE, 0,
                fast, ref);
    }
    compare("hat exact dual", &scenes[0], &f_hat, &g, FC_PIXEL_CENTRE, 0, fast, ref);
    compare("hat exact dual", &scenes[4], &f_hat, &g, FC_PIXEL_AVERAGE, 0, fast, ref);
    compare("box film", &scenes[0], &f_box, &g, FC_PIXEL_AVERAGE, 0, fast, ref);
    compare("box film", &scenes[5], &f_box, &g, FC_PIXEL_AVERAGE, 0, fast, ref);
    compare("open aperture", &scenes[1], &f_open, &g, FC_PIXEL_CENTRE, 0, fast, ref);
    /* ground truth (its reference is slow: a smaller image) */
    compare("bell compact dual", &scenes[0], &f_bell, &gs, FC_PIXEL_AVERAGE, 1, fast, ref);
    compare("bell compact dual", &scenes[4], &f_bell, &gs, FC_PIXEL_AVERAGE, 2, fast, ref);
    compare("bell compact dual", &scenes[6], &f_bell, &gs, FC_PIXEL_AVERAGE, 1, fast, ref);
    compare("box film", &scenes[5], &f_box, &gs, FC_PIXEL_AVERAGE, 1, fast, ref);
    free(fast), free(ref);

    fc_forward_options bad;
    EXPECT_OK(fc_forward_options_default(&bad));
    EXPECT(bad.image_tol > 0.0);
    bad.image_tol = -1.0;
    double one[64 * 48];
    EXPECT_EQ(fc_forward_image(&disk, &g, 0, 0, &f_bell, &bad, one, n), FC_ERR_INVALID_ARGUMENT);
}

/* ---- real sensor size: shadow lines as cell cuts, interpolated averages against exact pixels ---- */

/* Q along x of the ray from the LED's outline point at φ through the knot x_k. */
static double outline_shadow(const fc_source *led, double phi, double xk, double d)
{
    const fc_frame *f = &led->u.led.f;
    const double r = led->u.led.radius;
    const double px = f->c[0] + r * (cos(phi) * f->e1[0] + sin(phi) * f->e2[0]);
    const double pz = f->c[2] + r * (cos(phi) * f->e1[2] + sin(phi) * f->e2[2]);
    return xk - (px - xk) * d / pz;
}

static void test_real_size(void)
{
    fc_pose p = {{0.3, -0.2, 30.0}, {0.1, 0.05, -1.0}, 0.2};
    fc_source led;
    EXPECT_OK(fc_source_led(&led, &p, 2.0, 5.0, 0.5));
    fc_filter1d bell;
    fc_dual_spec spec = {
        .kind = FC_DUAL_COMPACT, .half_width = 1.0, .gen_degree = 1, .refine = 2, .objective = FC_DUAL_MIN_L2};
    EXPECT_OK(fc_dual_design(FC_BASIS_BELL, &spec, &bell, NULL));
    const fc_head_filter f = {&bell, NULL, FC_FILTER_DUAL, 1.0};
    const fc_scan_geometry g = {
        .h = 4.0, .d = 30.0, .nx = 1, .ny = 1, .pitch_x = 0.01, .pitch_y = 0.01, .width = 640, .height = 480};
    fc_forward_options o, r;
    EXPECT_OK(fc_forward_options_default(&o));
    o.pixel = FC_PIXEL_AVERAGE, o.threads = 2;
    r = o, r.order = 8, r.image_tol = 0.0;
    fc_head_ctx h;
    EXPECT_OK(head_ctx_init(&h, &led, &g, 0, 0, &f, &r));

    /* the columns are the extremes over the outline of the shadow through each knot (brute force over φ) */
    double cols[64];
    const size_t ncols = shadow_lines(&h, 0, cols, 64);
    size_t found = 0;
    for (int32_t k = 0; k <= h.kx.f->npieces; ++k) {
        const double xk = h.kx.lo + k * h.kx.h * h.kx.f->step;
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < 200000; ++i) {
            const double q = outline_shadow(&led, 2.0 * 3.14159265358979323846 * i / 200000, xk, g.d);
            lo = fmin(lo, q), hi = fmax(hi, q);
        }
        const double ext[2] = {lo, hi};
        for (int e = 0; e < 2; ++e) {
            const double u = (ext[e] - h.xm) / g.pitch_x + 0.5 * g.width - 0.5;
            if (u <= 0.0 || u >= g.width - 1) {
                continue;
            }
            int match = 0;
            for (size_t c = 0; c < ncols; ++c) {
                match |= fabs(cols[c] - u) < 1e-3;
            }
            EXPECT(match);
            found += (size_t)match;
        }
    }
    EXPECT(found == ncols && ncols >= 2); /* all of them, and this image has some */

    /* images at 640 × 480 against the exact model at order 8 on sampled pixels and those next to every line */
    double rows[64];
    const size_t nrows = shadow_lines(&h, 1, rows, 64);
    const size_t n = (size_t)g.width * g.height;
    double *img = malloc(sizeof(double) * n);
    EXPECT(img != NULL);
    if (!img) {
        return;
    }
    for (int what = 0; what < 3; ++what) {
        if (what == 0) {
            EXPECT_OK(fc_forward_image(&led, &g, 0, 0, &f, &o, img, n));
        } else {
            EXPECT_OK(fc_ground_truth_image(&led, &g, 0, 0, &f, what == 1 ? FC_GT_EXACT : FC_GT_APPROX, &o, img, n));
        }
        double scale = 0.0, err = 0.0;
        for (size_t k = 0; k < n; ++k) {
            scale = fmax(scale, fabs(img[k]));
        }
        int samples = 0;
        for (int32_t j = 0; j < g.height; ++j) {
            for (int32_t i = 0; i < g.width; ++i) {
                int pick = (i * 7 + j * 13) % 997 == 0;
                for (size_t c = 0; c < ncols; ++c) {
                    pick |= fabs(i - cols[c]) < 1.6 && j % 24 == 0;
                }
                for (size_t c = 0; c < nrows; ++c) {
                    pick |= fabs(j - rows[c]) < 1.6 && i % 32 == 0;
                }
                if (!pick) {
                    continue;
                }
                double px[4], ref = 0.0;
                head_pixel_rect(&h, i, j, px);
                if (what) {
                    ref = gt_emitter_pixel(&h, &led, px, what == 2);
                } else { /* the exact model's pixel rule: 4 × 4 Gauss nodes of the irradiance */
                    const double gx[2] = {0.3399810435848563, 0.8611363115940526};
                    const double gw[2] = {0.6521451548625461, 0.3478548451374538};
                    for (int a = 0; a < 4; ++a) {
                        for (int b = 0; b < 4; ++b) {
                            const double xa = (a < 2 ? -1.0 : 1.0) * gx[a % 2], xb = (b < 2 ? -1.0 : 1.0) * gx[b % 2];
                            double e = 0.0;
                            EXPECT_OK(fc_forward_irradiance_at(&led, &g, 0, 0, &f, &r,
                                                               0.5 * (px[0] + px[1]) + 0.5 * (px[1] - px[0]) * xa,
                                                               0.5 * (px[2] + px[3]) + 0.5 * (px[3] - px[2]) * xb, &e));
                            ref += 0.25 * gw[a % 2] * gw[b % 2] * e;
                        }
                    }
                }
                err = fmax(err, fabs(img[(int64_t)j * g.width + i] - ref));
                ++samples;
            }
        }
        fprintf(stderr, "640x480, tilted LED, %s: %zu + %zu shadow lines, %d exact pixels, max diff %.2e of max\n",
                what == 0   ? "average"
                : what == 1 ? "gt exact"
                            : "gt approx",
                ncols, nrows, samples, err / scale);
        EXPECT(err <= 1e-4 * scale);
    }
    free(img);
}

int main(void)
{
    test_interpolator();
    test_interpolated_averages();
    test_shared_lattice();
    test_real_size();
    test_forward();
    TEST_DONE();
}
