/* Tests of the separable disk factors (filtercam/separable.h) against closed forms: behind an open aperture the
 * chord factor is a Gaussian integral, (d/2)·√(π/t)·[erf(√t(B − q)/d) − erf(√t(A − q)/d)] over the interval's
 * preimage [A, B] ∩ support, and the point factor the Gaussian itself; exponents up to 60 make the chord table cut
 * the aperture's one piece into many cells and the point factor carry the Gaussian over many anchors.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <string.h>

#include "check.h"
#include "filtercam/forward.h"
#include "filtercam/separable.h"

#define NQ 5
#define NK 6
#define NT 4

static const double CENTRE = 0.4, H = 2.0, KAPPA = 2.2, D = 20.0;
static const double Q[NQ] = {-3.0, -0.7, 0.0, 1.9, 4.2}, QW[NQ] = {1, 1, 1, 1, 1};
static const int64_t PIX[NQ] = {0, 1, 2, 3, 4};
static const double T[NT] = {0.0, 0.8, 9.0, 60.0};

static double gauss_integral(double t, double q, double a, double b)
{
    if (!(b > a)) {
        return 0.0;
    }
    if (t == 0.0) {
        return b - a;
    }
    const double s = sqrt(t) / D;
    return 0.5 / s * sqrt(acos(-1.0)) * (erf(s * (b - q)) - erf(s * (a - q)));
}

static void test_chord_factor(void)
{
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(3.0, &open)); /* 1 on [−3, 3) · h: [−5.6, 6.4] on S */
    const double lo_s = CENTRE - 3.0 * H, hi_s = CENTRE + 3.0 * H;
    /* inside, across either edge, covering the support, outside it, empty */
    const double lo[NK] = {-2.0, -30.0, 5.0, -80.0, 40.0, 1.0}, hi[NK] = {3.0, -4.0, 25.0, 80.0, 60.0, 1.0};
    const fc_sep_axis axis = {&open, CENTRE, H, Q, QW, PIX, NQ, NQ};
    const fc_sep_terms terms = {KAPPA, D, T, NT, 2};
    double out[NQ * NT * NK];
    EXPECT_OK(fc_sep_chord_factor(&axis, &terms, lo, hi, NK, out, NQ * NT * NK));
    for (int i = 0; i < NQ; ++i) {
        for (int r = 0; r < NT; ++r) {
            for (int k = 0; k < NK; ++k) {
                const double a = fmax(lo_s, (lo[k] + (KAPPA - 1.0) * Q[i]) / KAPPA);
                const double b = fmin(hi_s, (hi[k] + (KAPPA - 1.0) * Q[i]) / KAPPA);
                const double want = gauss_integral(T[r], Q[i], a, b);
                EXPECT_NEAR(out[(i * NT + r) * NK + k], want, 1e-13 * (hi_s - lo_s));
            }
        }
    }
}

/* Contiguous intervals (a panel's texels: hi[k] = lo[k + 1]) take the kernel's shared ends: the same closed form,
 * texels outside the support, across both of its edges, inside, and an empty one. */
static void test_chord_factor_of_contiguous_intervals(void)
{
    enum { NTEX = 7 };
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(3.0, &open));
    const double lo_s = CENTRE - 3.0 * H, hi_s = CENTRE + 3.0 * H;
    const double edge[NTEX + 1] = {-40.0, -30.0, -3.0, 0.5, 0.5, 4.0, 20.0, 45.0};
    const fc_sep_axis axis = {&open, CENTRE, H, Q, QW, PIX, NQ, NQ};
    const fc_sep_terms terms = {KAPPA, D, T, NT, 2};
    double out[NQ * NT * NTEX];
    EXPECT_OK(fc_sep_chord_factor(&axis, &terms, edge, edge + 1, NTEX, out, NQ * NT * NTEX));
    for (int i = 0; i < NQ; ++i) {
        for (int r = 0; r < NT; ++r) {
            for (int k = 0; k < NTEX; ++k) {
                const double a = fmax(lo_s, (edge[k] + (KAPPA - 1.0) * Q[i]) / KAPPA);
                const double b = fmin(hi_s, (edge[k + 1] + (KAPPA - 1.0) * Q[i]) / KAPPA);
                EXPECT_NEAR(out[(i * NT + r) * NTEX + k], gauss_integral(T[r], Q[i], a, b), 1e-13 * (hi_s - lo_s));
            }
        }
    }
}

static void test_point_factor(void)
{
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(3.0, &open));
    const double p[NK] = {-9.0, -4.5, -1.0, 0.3, 2.7, 16.0}, w[NK] = {1.0, 0.5, 2.0, 1.5, 0.25, 3.0};
    const fc_sep_axis axis = {&open, CENTRE, H, Q, QW, PIX, NQ, NQ};
    const fc_sep_terms terms = {KAPPA, D, T, NT, 1};
    double out[NQ * NT * NK];
    EXPECT_OK(fc_sep_point_factor(&axis, &terms, p, w, NK, out, NQ * NT * NK));
    for (int i = 0; i < NQ; ++i) {
        for (int r = 0; r < NT; ++r) {
            for (int k = 0; k < NK; ++k) {
                const double x = (p[k] + (KAPPA - 1.0) * Q[i]) / KAPPA;
                const int inside = x >= CENTRE - 3.0 * H && x < CENTRE + 3.0 * H;
                const double want = inside ? w[k] * exp(-T[r] * (Q[i] - x) * (Q[i] - x) / (D * D)) : 0.0;
                EXPECT_NEAR(out[(i * NT + r) * NK + k], want, 1e-14 * 3.0);
            }
        }
    }
}

static void test_bad_input(void)
{
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(3.0, &open));
    const double lo[1] = {0.0}, hi[1] = {1.0};
    double out[NQ * NT];
    const fc_sep_axis axis = {&open, CENTRE, H, Q, QW, PIX, NQ, NQ};
    const fc_sep_terms flat = {1.0, D, T, NT, 1}; /* κ = 1: the emitter in S itself */
    EXPECT(fc_sep_chord_factor(&axis, &flat, lo, hi, 1, out, NQ * NT) == FC_ERR_INVALID_ARGUMENT);
    const fc_sep_terms terms = {KAPPA, D, T, NT, 1};
    EXPECT(fc_sep_chord_factor(&axis, &terms, hi, lo, 1, out, NQ * NT) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_sep_point_factor(&axis, &terms, lo, hi, 1, out, NQ * NT - 1) == FC_ERR_INVALID_ARGUMENT);
    const double negative[1] = {-1.0};
    const fc_sep_terms bad_t = {KAPPA, D, negative, 1, 1};
    EXPECT(fc_sep_point_factor(&axis, &bad_t, lo, hi, 1, out, NQ) == FC_ERR_INVALID_ARGUMENT);
    const int64_t unsorted[NQ] = {0, 2, 1, 3, 4};
    const fc_sep_axis shuffled = {&open, CENTRE, H, Q, QW, unsorted, NQ, NQ};
    EXPECT(fc_sep_point_factor(&shuffled, &terms, lo, hi, 1, out, NQ * NT) == FC_ERR_INVALID_ARGUMENT);
}

/* The jump correction behind the open aperture (jumps at its two edges): with a chord factor ≡ 1 the corrected
 * point factor summed over a disk's θ nodes is ∫ F dθ, the Gaussian integral over the disk's preimage ∩ support
 * (the Lagrange basis sums to 1), which the plain rule misses by up to a panel's share of the jump. */
static void test_jump_correction(void)
{
    enum { PANELS = 32, NODES = 4, NTH = PANELS * NODES };
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(3.0, &open));
    const double cx = 12.0, radius = 3.0, jumps[2] = {CENTRE - 3.0 * H, CENTRE + 3.0 * H}, pi = acos(-1.0);
    double gx[NODES], gw[NODES], edges[PANELS + 1], p[NTH], w[NTH];
    EXPECT_OK(fc_gauss_legendre(NODES, gx, gw));
    for (int e = 0; e <= PANELS; ++e) {
        edges[e] = -0.5 * pi + pi * e / PANELS;
    }
    for (int e = 0; e < PANELS; ++e) {
        for (int k = 0; k < NODES; ++k) {
            const double half = 0.5 * (edges[e + 1] - edges[e]), theta = edges[e] + half * (1.0 + gx[k]);
            p[e * NODES + k] = cx + radius * sin(theta);
            w[e * NODES + k] = half * gw[k] * radius * cos(theta) / KAPPA;
        }
    }
    const fc_sep_axis axis = {&open, CENTRE, H, Q, QW, PIX, NQ, NQ};
    static double plain[NQ * NT * NTH], fixed[NQ * NT * NTH];
    const fc_sep_disk disk = {cx, radius, edges, PANELS, NODES, w, jumps, 2};
    double worst_plain = 0.0;
    for (int32_t threads = 1; threads <= 3; threads += 2) {
        const fc_sep_terms terms = {KAPPA, D, T, NT, threads};
        EXPECT_OK(fc_sep_point_factor(&axis, &terms, p, w, NTH, plain, NQ * NT * NTH));
        memcpy(fixed, plain, sizeof fixed);
        EXPECT_OK(fc_sep_jump_correction(&axis, &terms, &disk, fixed, NQ * NT * NTH));
        for (int i = 0; i < NQ; ++i) {
            const double a = fmax(jumps[0], (cx - radius + (KAPPA - 1.0) * Q[i]) / KAPPA);
            const double b = fmin(jumps[1], (cx + radius + (KAPPA - 1.0) * Q[i]) / KAPPA);
            for (int r = 0; r < NT; ++r) {
                double sum = 0.0, sum_plain = 0.0;
                for (int k = 0; k < NTH; ++k) {
                    sum += fixed[(i * NT + r) * NTH + k];
                    sum_plain += plain[(i * NT + r) * NTH + k];
                }
                const double want = gauss_integral(T[r], Q[i], a, b);
                EXPECT_NEAR(sum, want, 1e-12 * 2.0 * radius / KAPPA);
                worst_plain = fmax(worst_plain, fabs(sum_plain - want));
            }
        }
    }
    EXPECT(worst_plain > 1e-3 * 2.0 * radius / KAPPA); /* some node sees a jump inside the disk */
    const fc_sep_terms terms = {KAPPA, D, T, NT, 1};
    const fc_sep_disk too_many = {cx, radius, edges, PANELS / 4, FC_SEP_MAX_PANEL_NODES + 1, w, jumps, 2};
    EXPECT(fc_sep_jump_correction(&axis, &terms, &too_many, fixed,
                                  NQ * NT * (PANELS / 4) * (FC_SEP_MAX_PANEL_NODES + 1)) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_sep_jump_correction(&axis, &terms, NULL, fixed, NQ * NT * NTH) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_sep_jump_correction(&axis, &terms, &disk, fixed, NQ * NT * NTH - 1) == FC_ERR_INVALID_ARGUMENT);
}

int main(void)
{
    test_chord_factor();
    test_chord_factor_of_contiguous_intervals();
    test_point_factor();
    test_bad_input();
    test_jump_correction();
    TEST_DONE();
}
