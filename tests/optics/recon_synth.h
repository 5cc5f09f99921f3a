/* Test helpers for the reconstruction tests: a light field lying exactly in span{Ψ}, its analytic values, and its
 * synthetic measurement computed by integration (independently of the reconstruction code).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_OPTICS_RECON_SYNTH_H
#define FILTERCAM_TESTS_OPTICS_RECON_SYNTH_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/basis.h"
#include "filtercam/reconstruct.h"

/** A synthetic scan: geometry, bases, the coefficients L[m][n][row][col] of the light field, the images. */
typedef struct synth {
    fc_scan_geometry g;
    fc_basis_kind basis, sensor;
    fc_filter1d phi, dual, sphi;
    int exact_psi; /* 1: Ψ = Φ·Φ^M/G (exact mode's basis); 0: Ψ = Φ·Φ^M (approximate mode's basis) */
    double *coef;  /* nx·ny·H·W */
    float *e;      /* nx·ny·H·W measured images */
} synth;

static inline size_t synth_index(const fc_scan_geometry *g, int64_t m, int64_t n, int64_t r, int64_t c)
{
    return (size_t)(((m * g->ny + n) * g->height + r) * g->width + c);
}

static inline double synth_urand(unsigned *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

static inline double synth_geom(const fc_scan_geometry *g, double a, double b)
{
    const double q = 1.0 + a * a + b * b;
    return 1.0 / (g->d * g->d * q * q);
}

/** The compact dual the reconstruction tests use for `basis`: C¹ piecewise quadratic on knots ½, min-L2, on the
 *  smallest support the existence table of docs/bases.md §4 allows (box 1.25, B3 2.75, others 2.25). */
static inline fc_dual_spec synth_compact_dual(fc_basis_kind basis)
{
    fc_dual_spec d;
    memset(&d, 0, sizeof d);
    d.kind = FC_DUAL_COMPACT;
    d.gen_degree = 2;
    d.refine = 2;
    d.half_width = basis == FC_BASIS_BOX ? 1.25 : basis == FC_BASIS_BSPLINE3 ? 2.75 : 2.25;
    return d;
}

/** Allocate and fill random positive coefficients. */
static inline int synth_init(synth *s, const fc_scan_geometry *g, fc_basis_kind basis, const fc_dual_spec *dual,
                             fc_basis_kind sensor, int exact_psi, unsigned seed)
{
    memset(s, 0, sizeof *s);
    s->g = *g;
    s->basis = basis;
    s->sensor = sensor;
    s->exact_psi = exact_psi;
    if (fc_basis_filter(basis, &s->phi) || fc_basis_filter(sensor, &s->sphi)) {
        return -1;
    }
    if (fc_dual_design(basis, dual, &s->dual, NULL)) {
        return -1;
    }
    const size_t n = synth_index(g, g->nx, 0, 0, 0);
    s->coef = malloc(sizeof(double) * n);
    s->e = malloc(sizeof(float) * n);
    if (!s->coef || !s->e) {
        return -1;
    }
    for (size_t i = 0; i < n; ++i) {
        s->coef[i] = 0.5 + synth_urand(&seed);
    }
    return 0;
}

static inline void synth_free(synth *s)
{
    free(s->coef);
    free(s->e);
}

/** Sensor-basis value of pixel k of a head at sensor-local coordinate s (mm) along an axis of `npix` pixels. */
static inline double synth_sensor(const synth *s, double sc, int k, int npix, double pitch)
{
    return fc_filter_eval(&s->sphi, sc / pitch + 0.5 * npix - 0.5 - k);
}

/** Analytic L̃(x, y, a, b) of the synthetic light field (zero coefficients outside the scanned grid and sensor). */
static inline double synth_truth(const synth *s, double x, double y, double a, double b)
{
    const fc_scan_geometry *g = &s->g;
    double sum = 0.0;
    for (int m = 0; m < g->nx; ++m) {
        const double wx = fc_filter_eval(&s->phi, (x - g->x0) / g->h - m);
        if (wx == 0.0) {
            continue;
        }
        for (int n = 0; n < g->ny; ++n) {
            const double wy = fc_filter_eval(&s->phi, (y - g->y0) / g->h - n);
            if (wy == 0.0) {
                continue;
            }
            const double sc = x - (g->x0 + m * g->h) + a * g->d, tc = y - (g->y0 + n * g->h) + b * g->d;
            const double uc = sc / g->pitch_x + 0.5 * g->width - 0.5, ur = tc / g->pitch_y + 0.5 * g->height - 0.5;
            for (int r = (int)floor(ur) - 4; r <= (int)floor(ur) + 4; ++r) { /* sensor bases reach ≤ 2 pixels */
                if (r < 0 || r >= g->height) {
                    continue;
                }
                const double wr = synth_sensor(s, tc, r, g->height, g->pitch_y);
                if (wr == 0.0) {
                    continue;
                }
                for (int c = (int)floor(uc) - 4; c <= (int)floor(uc) + 4; ++c) {
                    if (c < 0 || c >= g->width) {
                        continue;
                    }
                    const double wc = synth_sensor(s, sc, c, g->width, g->pitch_x);
                    if (wc != 0.0) {
                        sum += wx * wy * wr * wc * s->coef[synth_index(g, m, n, r, c)];
                    }
                }
            }
        }
    }
    return s->exact_psi ? sum / synth_geom(g, a, b) : sum;
}

/** Fill the output array of a reconstruction's expected values. */
static inline void synth_expected(const synth *s, const fc_recon_params *p, float *want)
{
    const fc_scan_geometry *g = &s->g;
    for (int pp = 0; pp < p->out_nx; ++pp) {
        for (int q = 0; q < p->out_ny; ++q) {
            for (int r = 0; r < g->height; ++r) {
                for (int c = 0; c < g->width; ++c) {
                    const double a = (c + 0.5 - 0.5 * g->width) * g->pitch_x / g->d;
                    const double b = (r + 0.5 - 0.5 * g->height) * g->pitch_y / g->d;
                    const size_t i = (((size_t)pp * p->out_ny + q) * g->height + r) * g->width + c;
                    want[i] =
                        (float)synth_truth(s, p->out_x0 + pp * p->out_step_x, p->out_y0 + q * p->out_step_y, a, b);
                }
            }
        }
    }
}

/** Views on contiguous (n0, n1, H, W) arrays. */
static inline fc_view4f synth_view(const float *data, const fc_scan_geometry *g, int64_t n0, int64_t n1)
{
    fc_view4f v = {data, {n0, n1, g->height, g->width}, {n1 * g->height * g->width, g->height * g->width, g->width, 1}};
    return v;
}

static inline fc_view4f_mut synth_view_mut(float *data, const fc_scan_geometry *g, int64_t n0, int64_t n1)
{
    fc_view4f_mut v = {
        data, {n0, n1, g->height, g->width}, {n1 * g->height * g->width, g->height * g->width, g->width, 1}};
    return v;
}

#endif
