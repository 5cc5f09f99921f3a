/* Tests of the separable disk factors (filtercam/separable.h) against closed forms: behind an open aperture the
 * chord factor is a Gaussian integral, (d/2)·√(π/t)·[erf(√t(B − q)/d) − erf(√t(A − q)/d)] over the interval's
 * preimage [A, B] ∩ support, and the point factor the Gaussian itself; exponents up to 60 make the chord table cut
 * the aperture's one piece into many cells and the point factor carry the Gaussian over many anchors.
 * SPDX-License-Identifier: MIT */
#include <math.h>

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

int main(void)
{
    test_chord_factor();
    test_point_factor();
    test_bad_input();
    TEST_DONE();
}
