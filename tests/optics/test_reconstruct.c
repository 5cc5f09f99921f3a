/* Exact reconstruction (Eq. 7) of noise-free synthetic measurements of a light field in span{Ψ} equals the
 * analytic L̃ to 1e-4 relative (float32), for every basis, exact and compact duals, aligned and non-aligned h/p,
 * head-grid and finer output grids, box and hat sensor bases; edge policies; thread-count independence; bad input.
 * SPDX-License-Identifier: MIT */
#include <stdio.h>

#include "check.h"
#include "recon_synth.h"

/* Pixel average over head-m pixel c of head-i sensor basis function k, shift = (x_m − x_i)/p in pixels: the
 * non-zero (k, weight) pairs for every c, as ∫box(u)·Φ^M(u − (k − c − shift)) du. Returns the count per c. */
static int overlap_list(const synth *s, double shift, int npix, int c, int *ks, double *ws)
{
    fc_filter1d box;
    (void)fc_bspline_filter(0, &box);
    int n = 0;
    const int k0 = (int)floor(c + shift) - 6;
    for (int k = k0; k <= k0 + 12; ++k) {
        if (k < 0 || k >= npix) {
            continue;
        }
        double o = 0.0;
        (void)fc_filter_integrate_product(&box, &s->sphi, k - c - shift, &o);
        if (o != 0.0) {
            ks[n] = k;
            ws[n++] = o;
        }
    }
    return n;
}

/* The measurement of the exact-Ψ light field: E_mn = Σ_ij B_mi B_nj Σ_kl L_ijlk O(m,i,c,k) O(n,j,r,l) with
 * B_mi = ∫Φ′_mΦ_i (library quadrature of the dual against the basis) and O the pixel average of head i's sensor
 * basis function k over head m's pixel c — computed without any use of the reconstruction code. */
#define OV_MAX 16
typedef struct overlaps {
    int n;
    int k[OV_MAX];
    double w[OV_MAX];
} overlaps;

static overlaps *axis_overlaps(const synth *s, int nheads, double h, double pitch, int npix)
{
    overlaps *o = calloc((size_t)(2 * nheads - 1) * (size_t)npix, sizeof *o);
    if (!o) {
        return NULL;
    }
    for (int dm = -(nheads - 1); dm <= nheads - 1; ++dm) {
        for (int c = 0; c < npix; ++c) {
            overlaps *e = &o[(size_t)(dm + nheads - 1) * (size_t)npix + (size_t)c];
            e->n = overlap_list(s, dm * h / pitch, npix, c, e->k, e->w);
        }
    }
    return o;
}

static void measure_exact(synth *s)
{
    const fc_scan_geometry *g = &s->g;
    double bx[16][16], by[16][16];
    for (int m = 0; m < g->nx; ++m) {
        for (int i = 0; i < g->nx; ++i) {
            (void)fc_filter_integrate_product(&s->dual, &s->phi, (double)(i - m), &bx[m][i]);
        }
    }
    for (int n = 0; n < g->ny; ++n) {
        for (int j = 0; j < g->ny; ++j) {
            (void)fc_filter_integrate_product(&s->dual, &s->phi, (double)(j - n), &by[n][j]);
        }
    }
    overlaps *ox = axis_overlaps(s, g->nx, g->h, g->pitch_x, g->width);
    overlaps *oy = axis_overlaps(s, g->ny, g->h, g->pitch_y, g->height);
    EXPECT(ox && oy);
    for (int m = 0; m < g->nx && ox && oy; ++m) {
        for (int n = 0; n < g->ny; ++n) {
            for (int r = 0; r < g->height; ++r) {
                for (int c = 0; c < g->width; ++c) {
                    double e = 0.0;
                    for (int i = 0; i < g->nx; ++i) {
                        if (bx[m][i] == 0.0) {
                            continue;
                        }
                        const overlaps *wx = &ox[(size_t)(m - i + g->nx - 1) * (size_t)g->width + (size_t)c];
                        for (int j = 0; j < g->ny; ++j) {
                            if (by[n][j] == 0.0) {
                                continue;
                            }
                            const overlaps *wy = &oy[(size_t)(n - j + g->ny - 1) * (size_t)g->height + (size_t)r];
                            for (int a = 0; a < wy->n; ++a) {
                                for (int b = 0; b < wx->n; ++b) {
                                    e += bx[m][i] * by[n][j] * wy->w[a] * wx->w[b] *
                                         s->coef[synth_index(g, i, j, wy->k[a], wx->k[b])];
                                }
                            }
                        }
                    }
                    s->e[synth_index(g, m, n, r, c)] = (float)e;
                }
            }
        }
    }
    free(ox);
    free(oy);
}

/* max |got − want| / max |want| over the samples where got is not NaN; *valid counts them. */
static double rel_error(const float *got, const float *want, size_t n, size_t *valid)
{
    double num = 0.0, den = 0.0;
    *valid = 0;
    for (size_t i = 0; i < n; ++i) {
        den = fmax(den, fabs(want[i]));
        if (isnan(got[i])) {
            continue;
        }
        ++*valid;
        num = fmax(num, fabs((double)got[i] - want[i]));
    }
    return den > 0 ? num / den : num;
}

static fc_scan_geometry small_geometry(double h)
{
    fc_scan_geometry g = {.h = h,
                          .d = 2.0,
                          .x0 = -0.8,
                          .y0 = 0.3,
                          .nx = 5,
                          .ny = 4,
                          .pitch_x = 0.05,
                          .pitch_y = 0.05,
                          .width = 32,
                          .height = 28};
    return g;
}

/* One configuration: build, measure, reconstruct (edge ZERO must match everywhere; edge NaN where valid). */
static void run_exact(fc_basis_kind basis, const fc_dual_spec *dual, fc_basis_kind sensor, double h, int refine_out,
                      const char *label)
{
    fc_scan_geometry g = small_geometry(h);
    synth s;
    EXPECT_OK(synth_init(&s, &g, basis, dual, sensor, 1, 1234u + (unsigned)basis));
    measure_exact(&s);
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.basis = basis;
    p.dual = *dual;
    p.sensor_basis = sensor;
    p.threads = 3;
    p.edge = FC_EDGE_ZERO;
    if (refine_out > 1) {
        p.out_step_x = p.out_step_y = h / refine_out;
        p.out_nx = (g.nx - 1) * refine_out + 1;
        p.out_ny = (g.ny - 1) * refine_out + 1;
    }
    const size_t nout = (size_t)p.out_nx * p.out_ny * g.height * g.width;
    float *got = malloc(sizeof(float) * nout), *want = malloc(sizeof(float) * nout);
    EXPECT(got && want);
    synth_expected(&s, &p, want);
    fc_view4f ev = synth_view(s.e, &g, g.nx, g.ny);
    fc_view4f_mut ov = synth_view_mut(got, &g, p.out_nx, p.out_ny);
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &ov, NULL));
    size_t valid = 0;
    const double err_zero = rel_error(got, want, nout, &valid);
    EXPECT(valid == nout);
    EXPECT(err_zero < 1e-4);
    p.edge = FC_EDGE_NAN;
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &ov, NULL));
    const double err_nan = rel_error(got, want, nout, &valid);
    EXPECT(err_nan < 1e-4);
    int interp = 0;
    EXPECT_OK(fc_basis_is_interpolating(basis, &interp));
    EXPECT(valid > 0); /* the interior is determined ... */
    if (!interp || refine_out > 1) {
        EXPECT(valid < nout); /* ... the rim (sensor edge, grid edge) is not */
    }
    printf("exact %-9s %-22s h/p=%5.2f out/h=%d: rel err %.2e (zero edges), %.2e on %zu/%zu valid (NaN edges)\n",
           fc_basis_name(basis), label, h / g.pitch_x, refine_out, err_zero, err_nan, valid, nout);
    free(got);
    free(want);
    synth_free(&s);
}

static void test_exact_all(void)
{
    for (int b = 0; b < (int)FC_BASIS_COUNT_; ++b) {
        fc_dual_spec exact;
        EXPECT_OK(fc_dual_default_spec((fc_basis_kind)b, &exact));
        const fc_dual_spec compact = synth_compact_dual((fc_basis_kind)b);
        run_exact((fc_basis_kind)b, &exact, FC_BASIS_BOX, 0.2, 1, "exact dual");
        run_exact((fc_basis_kind)b, &compact, FC_BASIS_BOX, 0.185, 3, "compact dual r2 q2");
        run_exact((fc_basis_kind)b, &exact, FC_BASIS_HAT, 0.185, 1, "exact dual, hat sensor");
    }
    fc_dual_spec bs3;
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_BSPLINE3, &bs3));
    run_exact(FC_BASIS_BSPLINE3, &bs3, FC_BASIS_BSPLINE3, 0.2, 2, "exact dual, B3 sensor");
}

static void test_threads_and_input(void)
{
    fc_scan_geometry g = small_geometry(0.185);
    fc_dual_spec dual;
    EXPECT_OK(fc_dual_default_spec(FC_BASIS_BSPLINE2, &dual));
    synth s;
    EXPECT_OK(synth_init(&s, &g, FC_BASIS_BSPLINE2, &dual, FC_BASIS_BOX, 1, 99u));
    for (size_t i = 0; i < synth_index(&g, g.nx, 0, 0, 0); ++i) {
        s.e[i] = (float)s.coef[i];
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.basis = FC_BASIS_BSPLINE2;
    p.out_step_x = p.out_step_y = 0.1;
    p.out_nx = p.out_ny = 13;
    p.edge = FC_EDGE_ZERO;
    const size_t nout = (size_t)p.out_nx * p.out_ny * g.height * g.width;
    float *ref = malloc(sizeof(float) * nout), *got = malloc(sizeof(float) * nout);
    float *vref = malloc(sizeof(float) * nout), *vgot = malloc(sizeof(float) * nout);
    EXPECT(ref && got && vref && vgot);
    fc_view4f ev = synth_view(s.e, &g, g.nx, g.ny);
    fc_view4f_mut o1 = synth_view_mut(ref, &g, p.out_nx, p.out_ny), v1 = synth_view_mut(vref, &g, p.out_nx, p.out_ny);
    fc_view4f_mut o2 = synth_view_mut(got, &g, p.out_nx, p.out_ny), v2 = synth_view_mut(vgot, &g, p.out_nx, p.out_ny);
    for (int mode = 0; mode < 2; ++mode) {
        p.mode = (fc_recon_mode)mode;
        p.threads = 1;
        EXPECT_OK(fc_reconstruct(&g, &p, &ev, &ev, &o1, &v1));
        for (int t = 2; t <= 8; t += 3) {
            p.threads = t;
            EXPECT_OK(fc_reconstruct(&g, &p, &ev, &ev, &o2, &v2));
            EXPECT(memcmp(ref, got, sizeof(float) * nout) == 0);
            EXPECT(memcmp(vref, vgot, sizeof(float) * nout) == 0);
        }
    }
    /* strided (transposed-position) input gives the same result as contiguous input */
    float *tr = malloc(sizeof(float) * synth_index(&g, g.nx, 0, 0, 0));
    EXPECT(tr != NULL);
    fc_view4f et = {tr, {g.nx, g.ny, g.height, g.width}, {g.height * g.width, g.nx * g.height * g.width, g.width, 1}};
    for (int m = 0; m < g.nx; ++m) {
        for (int n = 0; n < g.ny; ++n) {
            memcpy(tr + (size_t)(n * g.nx + m) * g.height * g.width, s.e + synth_index(&g, m, n, 0, 0),
                   sizeof(float) * g.height * g.width);
        }
    }
    p.threads = 2;
    EXPECT_OK(fc_reconstruct(&g, &p, &et, NULL, &o2, NULL));
    EXPECT(memcmp(ref, got, sizeof(float) * nout) == 0);
    free(tr);
    /* bad input: clear codes, nothing written out of bounds */
    fc_recon_params bad = p;
    bad.threads = 0;
    EXPECT(fc_reconstruct(&g, &bad, &ev, NULL, &o1, NULL) == FC_ERR_INVALID_ARGUMENT);
    bad = p;
    bad.out_step_x = -1.0;
    EXPECT(fc_reconstruct(&g, &bad, &ev, NULL, &o1, NULL) == FC_ERR_INVALID_ARGUMENT);
    bad = p;
    bad.mode = (fc_recon_mode)5;
    EXPECT(fc_reconstruct(&g, &bad, &ev, NULL, &o1, NULL) == FC_ERR_INVALID_ARGUMENT);
    fc_view4f short_e = ev;
    short_e.shape[2] -= 1;
    EXPECT(fc_reconstruct(&g, &p, &short_e, NULL, &o1, NULL) == FC_ERR_INVALID_ARGUMENT);
    fc_view4f_mut short_o = o1;
    short_o.shape[0] += 1;
    EXPECT(fc_reconstruct(&g, &p, &ev, NULL, &short_o, NULL) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_reconstruct(&g, &p, &ev, NULL, &o1, &v1) == FC_ERR_INVALID_ARGUMENT); /* variance out, none in */
    fc_view4f_mut rep = o1;
    rep.stride[2] = 0; /* rows would overwrite each other */
    EXPECT(fc_reconstruct(&g, &p, &ev, NULL, &rep, NULL) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_reconstruct(&g, &p, NULL, NULL, &o1, NULL) == FC_ERR_NULL_ARGUMENT);
    bad = p;
    bad.sensor_basis = FC_BASIS_HAT;
    EXPECT(fc_reconstruct(&g, &bad, &ev, &ev, &o1, &v1) == FC_ERR_UNSUPPORTED);
    fc_scan_geometry gbad = g;
    gbad.d = 0.0;
    EXPECT(fc_reconstruct(&gbad, &p, &ev, NULL, &o1, NULL) == FC_ERR_INVALID_ARGUMENT);
    fc_lightfield_meta meta;
    EXPECT_OK(fc_recon_meta(&g, &p, &meta));
    EXPECT_NEAR(meta.dir_a0, (0.5 - 16.0) * 0.05 / 2.0, 1e-15);
    EXPECT_NEAR(meta.dir_step_b, 0.025, 1e-15);
    EXPECT(meta.pos_nx == 13 && meta.dir_na == 32 && meta.dir_nb == 28);
    free(ref);
    free(got);
    free(vref);
    free(vgot);
    synth_free(&s);
}

int main(void)
{
    test_exact_all();
    test_threads_and_input();
    TEST_DONE();
}
