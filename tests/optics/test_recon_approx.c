/* Approximate reconstruction (Eq. 11–12) of a light field in span{Φ·Φ^M} (the tensor-product Ψ of Sec. 3.3) stays
 * within the Section-3.4 bound: per coefficient |error| ≤ Σ_i |C_i|·∫|Φ′_jΦ_i|·E_r, with E_r = (max G − min G)/G0
 * over the filter support (∩ supp Φ_i) and the pixel, and the reconstruction sums |Φ|-weighted coefficient errors.
 * The measurement integrates G over filter and pixel by Gauss–Legendre per polynomial piece.
 * SPDX-License-Identifier: MIT */
#include <stdio.h>

#include "check.h"
#include "recon_synth.h"

#define NQ   4 /* GL nodes per polynomial piece of Φ′Φ (G is smooth on a piece: error ~ (piece·h/d)^8) */
#define NP   2 /* GL nodes per pixel axis */
#define MAXN 128

/* Quadrature of ∫ Φ′(u)Φ(u − dm) f(u) du (u relative to the filter's head): nodes u, weights w·Φ′Φ, on every
 * interval between the merged knots of both (so each interval is one polynomial piece); support [lo, hi]. */
typedef struct pair_rule {
    int n;
    double u[MAXN], w[MAXN];
    double lo, hi;
} pair_rule;

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void pair_rule_build(const synth *s, int dm, pair_rule *pr)
{
    const double lo = fmax(s->dual.x0, s->phi.x0 + dm);
    const double hi = fmin(s->dual.x0 + s->dual.npieces * s->dual.step, s->phi.x0 + s->phi.npieces * s->phi.step + dm);
    double knots[2 * FC_FILTER_MAX_PIECES + 4], xg[NQ], wg[NQ];
    int nk = 0;
    (void)fc_gauss_legendre(NQ, xg, wg);
    pr->n = 0;
    pr->lo = lo;
    pr->hi = hi;
    if (!(hi > lo)) {
        return;
    }
    knots[nk++] = lo;
    knots[nk++] = hi;
    for (int p = 0; p <= s->dual.npieces; ++p) {
        const double k = s->dual.x0 + p * s->dual.step;
        if (k > lo && k < hi) {
            knots[nk++] = k;
        }
    }
    for (int p = 0; p <= s->phi.npieces; ++p) {
        const double k = s->phi.x0 + p * s->phi.step + dm;
        if (k > lo && k < hi) {
            knots[nk++] = k;
        }
    }
    qsort(knots, (size_t)nk, sizeof knots[0], cmp_double);
    for (int i = 0; i + 1 < nk; ++i) {
        const double a = knots[i], b = knots[i + 1], c = 0.5 * (a + b), r = 0.5 * (b - a);
        if (!(r > 1e-12)) {
            continue;
        }
        for (int k = 0; k < NQ; ++k) {
            const double u = c + r * xg[k];
            EXPECT(pr->n < MAXN);
            if (pr->n == MAXN) {
                return;
            }
            pr->u[pr->n] = u;
            pr->w[pr->n++] = r * wg[k] * fc_filter_eval(&s->dual, u) * fc_filter_eval(&s->phi, u - dm);
        }
    }
}

/* ∫|Φ′Φ| by dense sampling (the product changes sign inside pieces; 1e-6-accurate is enough for a bound). */
static double kappa_dense(const synth *s, int dm, double lo, double hi)
{
    const int n = 20000;
    double sum = 0.0, du = (hi - lo) / n;
    for (int k = 0; k < n; ++k) {
        const double u = lo + (k + 0.5) * du;
        sum += fabs(fc_filter_eval(&s->dual, u) * fc_filter_eval(&s->phi, u - dm)) * du;
    }
    return sum * (1.0 + 1e-4); /* midpoint-rule slack */
}

static double gterm(const fc_scan_geometry *g, double a, double b)
{
    return synth_geom(g, a, b);
}

/* max and min of G over slopes a ∈ [a0, a1], b ∈ [b0, b1] (G decreases with a² + b²). */
static void g_range(const fc_scan_geometry *g, double a0, double a1, double b0, double b1, double *gmin, double *gmax)
{
    const double amin = (a0 <= 0 && a1 >= 0) ? 0 : fmin(fabs(a0), fabs(a1)), amax = fmax(fabs(a0), fabs(a1));
    const double bmin = (b0 <= 0 && b1 >= 0) ? 0 : fmin(fabs(b0), fabs(b1)), bmax = fmax(fabs(b0), fabs(b1));
    *gmax = gterm(g, amin, bmin);
    *gmin = gterm(g, amax, bmax);
}

static void run_approx(fc_basis_kind basis, const fc_dual_spec *dual, const char *label, double *worst_ratio)
{
    fc_scan_geometry g = {.h = 0.2,
                          .d = 1.0,
                          .x0 = 0.0,
                          .y0 = 0.0,
                          .nx = 3,
                          .ny = 3,
                          .pitch_x = 0.05,
                          .pitch_y = 0.05,
                          .width = 12,
                          .height = 12};
    const int shift = 4; /* h/p */
    synth s;
    EXPECT_OK(synth_init(&s, &g, basis, dual, FC_BASIS_BOX, 0, 4321u + (unsigned)basis));
    pair_rule pr[5];
    double kap[5];
    for (int dm = -2; dm <= 2; ++dm) {
        pair_rule_build(&s, dm, &pr[dm + 2]);
        kap[dm + 2] = kappa_dense(&s, dm, pr[dm + 2].lo, pr[dm + 2].hi);
    }
    double xp[NP], wp[NP];
    (void)fc_gauss_legendre(NP, xp, wp);
    const size_t nimg = synth_index(&g, g.nx, 0, 0, 0);
    double *bound = calloc(nimg, sizeof(double)); /* per measured coefficient (head j, pixel) */
    EXPECT(bound != NULL);
    for (int m = 0; m < g.nx; ++m) {
        for (int n = 0; n < g.ny; ++n) {
            for (int r = 0; r < g.height; ++r) {
                for (int c = 0; c < g.width; ++c) {
                    const double sc = (c + 0.5 - 0.5 * g.width) * g.pitch_x,
                                 tc = (r + 0.5 - 0.5 * g.height) * g.pitch_y;
                    const double g0 = gterm(&g, sc / g.d, tc / g.d);
                    double e = 0.0, bnd = 0.0;
                    for (int i = 0; i < g.nx; ++i) {
                        for (int j = 0; j < g.ny; ++j) {
                            const int kc = c + (m - i) * shift, kr = r + (n - j) * shift;
                            if (kc < 0 || kc >= g.width || kr < 0 || kr >= g.height) {
                                continue;
                            }
                            const pair_rule *px = &pr[i - m + 2], *py = &pr[j - n + 2];
                            if (px->n == 0 || py->n == 0) {
                                continue;
                            }
                            const double coef = s.coef[synth_index(&g, i, j, kr, kc)];
                            double integral = 0.0;
                            for (int is = 0; is < NP; ++is) {
                                for (int it = 0; it < NP; ++it) {
                                    const double ss = sc + 0.5 * g.pitch_x * xp[is], tt = tc + 0.5 * g.pitch_y * xp[it];
                                    double acc = 0.0;
                                    for (int a = 0; a < px->n; ++a) {
                                        const double sa = (ss - g.h * px->u[a]) / g.d;
                                        double row = 0.0;
                                        for (int b = 0; b < py->n; ++b) {
                                            row += py->w[b] * gterm(&g, sa, (tt - g.h * py->u[b]) / g.d);
                                        }
                                        acc += px->w[a] * row;
                                    }
                                    integral += 0.25 * wp[is] * wp[it] * acc;
                                }
                            }
                            e += coef * integral;
                            double gmin, gmax;
                            g_range(&g, (sc - 0.5 * g.pitch_x - g.h * px->hi) / g.d,
                                    (sc + 0.5 * g.pitch_x - g.h * px->lo) / g.d,
                                    (tc - 0.5 * g.pitch_y - g.h * py->hi) / g.d,
                                    (tc + 0.5 * g.pitch_y - g.h * py->lo) / g.d, &gmin, &gmax);
                            bnd += fabs(coef) * kap[i - m + 2] * kap[j - n + 2] * (gmax - gmin) / g0;
                        }
                    }
                    s.e[synth_index(&g, m, n, r, c)] = (float)e;
                    bound[synth_index(&g, m, n, r, c)] = bnd;
                }
            }
        }
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.mode = FC_RECON_APPROX;
    p.basis = basis;
    p.dual = *dual;
    p.edge = FC_EDGE_ZERO;
    p.threads = 2;
    float *got = malloc(sizeof(float) * nimg), *want = malloc(sizeof(float) * nimg);
    EXPECT(got && want);
    synth_expected(&s, &p, want);
    fc_view4f ev = synth_view(s.e, &g, g.nx, g.ny);
    fc_view4f_mut ov = synth_view_mut(got, &g, g.nx, g.ny);
    EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &ov, NULL));
    double worst = 0.0, max_err = 0.0, max_val = 0.0;
    for (int pp = 0; pp < g.nx; ++pp) {
        for (int q = 0; q < g.ny; ++q) {
            for (int r = 0; r < g.height; ++r) {
                for (int c = 0; c < g.width; ++c) {
                    double b = 0.0; /* Σ_j |Φ(P − j)| · bound of head j's coefficient at the sheared pixel */
                    for (int j1 = 0; j1 < g.nx; ++j1) {
                        for (int j2 = 0; j2 < g.ny; ++j2) {
                            const int kc = c + (pp - j1) * shift, kr = r + (q - j2) * shift;
                            const double w = fabs(fc_filter_eval(&s.phi, pp - j1) * fc_filter_eval(&s.phi, q - j2));
                            if (w == 0.0 || kc < 0 || kc >= g.width || kr < 0 || kr >= g.height) {
                                continue;
                            }
                            b += w * bound[synth_index(&g, j1, j2, kr, kc)];
                        }
                    }
                    const size_t k = synth_index(&g, pp, q, r, c);
                    const double err = fabs((double)got[k] - want[k]);
                    EXPECT(err <= b + 1e-5 * fabs(want[k]));
                    if (b > 0) {
                        worst = fmax(worst, err / b);
                    }
                    max_err = fmax(max_err, err);
                    max_val = fmax(max_val, fabs(want[k]));
                }
            }
        }
    }
    printf("approx %-9s %-18s max rel err %.3e, max err/bound %.3f\n", fc_basis_name(basis), label, max_err / max_val,
           worst);
    EXPECT(max_err / max_val > 1e-3); /* the approximation is really inexact here, so the check has teeth */
    *worst_ratio = fmax(*worst_ratio, worst);
    free(got);
    free(want);
    free(bound);
    synth_free(&s);
}

int main(void)
{
    double worst = 0.0;
    for (int b = 0; b < (int)FC_BASIS_COUNT_; ++b) {
        fc_dual_spec exact;
        EXPECT_OK(fc_dual_default_spec((fc_basis_kind)b, &exact));
        const fc_dual_spec compact = synth_compact_dual((fc_basis_kind)b);
        run_approx((fc_basis_kind)b, &exact, "exact dual", &worst);
        run_approx((fc_basis_kind)b, &compact, "compact r2 q2", &worst);
    }
    EXPECT(worst > 0.02); /* the bound is not vacuous */
    TEST_DONE();
}
