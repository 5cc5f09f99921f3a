/* Tests of the bases: closed-form values, partition of unity, interpolation, Gram sequences, exact quadrature.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>

#include "check.h"
#include "filtercam/basis.h"

static double urand(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)(*s >> 8) / 16777216.0;
}

static void test_closed_forms(void)
{
    fc_filter1d f;
    EXPECT_OK(fc_basis_filter(FC_BASIS_BOX, &f));
    EXPECT_NEAR(fc_filter_eval(&f, -0.5), 1.0, 0);
    EXPECT_NEAR(fc_filter_eval(&f, 0.5), 0.0, 0); /* half-open [−½, ½) */
    EXPECT_OK(fc_basis_filter(FC_BASIS_HAT, &f));
    EXPECT_NEAR(fc_filter_eval(&f, 0.3), 0.7, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, -0.8), 0.2, 1e-15);
    EXPECT_OK(fc_basis_filter(FC_BASIS_BELL, &f));
    for (double x = -1.2; x <= 1.2; x += 0.01) {
        const double ax = fabs(x);
        const double want = ax <= 0.5 ? 1.0 - 2.0 * x * x : ax <= 1.0 ? 2.0 * (1.0 - ax) * (1.0 - ax) : 0.0;
        EXPECT_NEAR(fc_filter_eval(&f, x), want, 1e-15);
    }
    EXPECT_OK(fc_basis_filter(FC_BASIS_BSPLINE2, &f));
    EXPECT_NEAR(fc_filter_eval(&f, 0.0), 0.75, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, 1.0), 0.125, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, 0.2), 0.75 - 0.04, 1e-15);
    EXPECT_OK(fc_basis_filter(FC_BASIS_BSPLINE3, &f));
    EXPECT_NEAR(fc_filter_eval(&f, 0.0), 2.0 / 3.0, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, 1.0), 1.0 / 6.0, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, 1.5), 0.125 / 6.0, 1e-15);
    EXPECT_NEAR(fc_filter_eval(&f, 0.5), 2.0 / 3.0 - 0.25 + 0.0625, 1e-15);
}

static void test_properties(void)
{
    unsigned seed = 7;
    for (int b = 0; b < (int)FC_BASIS_COUNT_; ++b) {
        fc_filter1d f;
        EXPECT_OK(fc_basis_filter((fc_basis_kind)b, &f));
        EXPECT_OK(fc_filter_validate(&f));
        double integral = 0.0;
        EXPECT_OK(fc_filter_integral(&f, &integral));
        EXPECT_NEAR(integral, 1.0, 1e-15);
        for (int i = 0; i < 2000; ++i) { /* partition of unity and symmetry */
            const double x = 8.0 * urand(&seed) - 4.0;
            double s = 0.0;
            for (int k = -6; k <= 6; ++k) {
                s += fc_filter_eval(&f, x - k);
            }
            EXPECT_NEAR(s, 1.0, 1e-14);
            if (b != FC_BASIS_BOX) {
                EXPECT_NEAR(fc_filter_eval(&f, x), fc_filter_eval(&f, -x), 1e-15);
            }
        }
        int interp = -1;
        EXPECT_OK(fc_basis_is_interpolating((fc_basis_kind)b, &interp));
        int at_integers = fabs(fc_filter_eval(&f, 0.0) - 1.0) < 1e-15;
        for (int k = 1; k <= 3; ++k) {
            at_integers &= fabs(fc_filter_eval(&f, k)) < 1e-15 && fabs(fc_filter_eval(&f, -k)) < 1e-15;
        }
        EXPECT(interp == at_integers);
        if (f.degree >= 1) { /* continuity at every knot */
            for (int32_t p = 0; p <= f.npieces; ++p) {
                const double x = f.x0 + p * f.step;
                EXPECT_NEAR(fc_filter_eval(&f, x - 1e-12), fc_filter_eval(&f, x + 1e-12), 1e-10);
            }
        }
        const char *name = fc_basis_name((fc_basis_kind)b);
        fc_basis_kind back;
        EXPECT(name != NULL);
        EXPECT_OK(fc_basis_from_name(name, &back));
        EXPECT(back == (fc_basis_kind)b);
    }
    fc_basis_kind k;
    EXPECT(fc_basis_from_name("gauss", &k) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_basis_name(FC_BASIS_COUNT_) == NULL);
}

static void test_gram(void)
{
    static const struct {
        fc_basis_kind kind;
        int n;
        double a[4];
    } want[] = {
        {FC_BASIS_BOX, 1, {1.0}},
        {FC_BASIS_HAT, 2, {2.0 / 3.0, 1.0 / 6.0}},
        {FC_BASIS_BELL, 2, {23.0 / 30.0, 7.0 / 60.0}},
        {FC_BASIS_BSPLINE2, 3, {11.0 / 20.0, 13.0 / 60.0, 1.0 / 120.0}},
        {FC_BASIS_BSPLINE3, 4, {151.0 / 315.0, 397.0 / 1680.0, 1.0 / 42.0, 1.0 / 5040.0}},
    };
    for (size_t i = 0; i < sizeof want / sizeof want[0]; ++i) {
        double a[8];
        size_t n = 0;
        EXPECT_OK(fc_basis_gram(want[i].kind, a, 8, &n));
        EXPECT(n == (size_t)want[i].n);
        for (int k = 0; k < want[i].n; ++k) {
            EXPECT_NEAR(a[k], want[i].a[k], 1e-15);
        }
        EXPECT(fc_basis_gram(want[i].kind, a, 0, &n) == FC_ERR_CAPACITY);
    }
}

static void test_quadrature(void)
{
    double x[64], w[64];
    for (int n = 1; n <= 40; ++n) {
        EXPECT_OK(fc_gauss_legendre(n, x, w));
        for (int deg = 0; deg <= 2 * n - 1; ++deg) {
            double s = 0.0;
            for (int i = 0; i < n; ++i) {
                s += w[i] * pow(x[i], deg);
            }
            EXPECT_NEAR(s, deg % 2 ? 0.0 : 2.0 / (deg + 1), 1e-14);
        }
        for (int i = 1; i < n; ++i) {
            EXPECT(x[i] > x[i - 1]);
        }
    }
    EXPECT(fc_gauss_legendre(0, x, w) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_gauss_legendre(65, x, w) == FC_ERR_INVALID_ARGUMENT);
    /* ∫ hat(x)·hat(x − 0.3) = the cubic B-spline's autocorrelation-type closed form: 2/3 − s² + |s|³/2 */
    fc_filter1d hat;
    EXPECT_OK(fc_basis_filter(FC_BASIS_HAT, &hat));
    for (double s = -2.2; s <= 2.2; s += 0.05) {
        double v = 0.0, as = fabs(s);
        EXPECT_OK(fc_filter_integrate_product(&hat, &hat, s, &v));
        const double want = as < 1   ? 2.0 / 3.0 - as * as + as * as * as / 2.0
                            : as < 2 ? (2 - as) * (2 - as) * (2 - as) / 6.0
                                     : 0.0;
        EXPECT_NEAR(v, want, 1e-15);
    }
    double bp[8];
    size_t n = 0;
    EXPECT_OK(fc_filter_breakpoints(&hat, bp, 8, &n));
    EXPECT(n == 3 && bp[0] == -1.0 && bp[1] == 0.0 && bp[2] == 1.0);
    EXPECT(fc_filter_breakpoints(&hat, bp, 2, &n) == FC_ERR_CAPACITY && n == 3);
    double lo, hi;
    EXPECT_OK(fc_filter_support(&hat, &lo, &hi));
    EXPECT(lo == -1.0 && hi == 1.0);
}

static void test_bad_input(void)
{
    fc_filter1d f;
    EXPECT(fc_basis_filter(FC_BASIS_COUNT_, &f) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_basis_filter(FC_BASIS_HAT, NULL) == FC_ERR_NULL_ARGUMENT);
    EXPECT(fc_bspline_filter(FC_FILTER_MAX_DEGREE + 1, &f) == FC_ERR_INVALID_ARGUMENT);
    EXPECT_OK(fc_basis_filter(FC_BASIS_HAT, &f));
    f.step = 0.0;
    EXPECT(fc_filter_validate(&f) == FC_ERR_INVALID_ARGUMENT);
    f.step = 1.0;
    f.npieces = FC_FILTER_MAX_PIECES + 1;
    EXPECT(fc_filter_validate(&f) == FC_ERR_INVALID_ARGUMENT);
    f.npieces = 2;
    f.coef[1][0] = NAN;
    EXPECT(fc_filter_validate(&f) == FC_ERR_INVALID_ARGUMENT);
    double v;
    EXPECT(fc_filter_integrate_product(&f, &f, 0.0, &v) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_filter_eval(&f, NAN) == 0.0);
    double xs[3] = {0.0, 0.5, 3.0}, out[3];
    EXPECT_OK(fc_basis_filter(FC_BASIS_HAT, &f));
    EXPECT_OK(fc_filter_eval_n(&f, xs, 1, 3, out, 1));
    EXPECT(out[0] == 1.0 && out[1] == 0.5 && out[2] == 0.0);
    EXPECT(fc_filter_eval_n(&f, xs, 0, 3, out, 1) == FC_ERR_INVALID_ARGUMENT);
}

int main(void)
{
    test_closed_forms();
    test_properties();
    test_gram();
    test_quadrature();
    test_bad_input();
    TEST_DONE();
}
