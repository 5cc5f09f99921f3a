/* Tests of the dual filters: biorthogonality (Eq. 3) of every basis/dual pair, the truncation bound of the exact
 * dual, the closed form of the hat's dual, compact duals (existence table, objectives, nonexistence).
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/basis.h"

static fc_dual_spec exact_spec(double tol)
{
    fc_dual_spec s;
    memset(&s, 0, sizeof s);
    s.kind = FC_DUAL_EXACT;
    s.tolerance = tol;
    return s;
}

static fc_dual_spec compact_spec(int degree, int refine, double half, fc_dual_objective obj)
{
    fc_dual_spec s;
    memset(&s, 0, sizeof s);
    s.kind = FC_DUAL_COMPACT;
    s.gen_degree = degree;
    s.refine = refine;
    s.half_width = half;
    s.objective = obj;
    return s;
}

static void test_exact_duals(void)
{
    for (int b = 0; b < (int)FC_BASIS_COUNT_; ++b) {
        fc_filter1d phi, dual;
        fc_dual_info info;
        EXPECT_OK(fc_basis_filter((fc_basis_kind)b, &phi));
        fc_dual_spec s = exact_spec(1e-13);
        EXPECT_OK(fc_dual_design((fc_basis_kind)b, &s, &dual, &info));
        double err = 1.0;
        EXPECT_OK(fc_biorth_error(&phi, &dual, &err));
        EXPECT(err < 1e-12);
        EXPECT(info.biorth_bound <= 1e-13);
        printf("exact dual %-9s rho=%.6f gamma=%.4f K=%3d bound=%.2e measured=%.2e L2=%.4f L1=%.4f\n",
               fc_basis_name((fc_basis_kind)b), info.decay, info.gamma, info.truncation, info.biorth_bound, err,
               info.l2_norm, info.l1_norm);
        /* the bound is honest at a loose tolerance: measured error ≤ bound, and truncation really matters */
        if (b != FC_BASIS_BOX) {
            s = exact_spec(1e-4);
            EXPECT_OK(fc_dual_design((fc_basis_kind)b, &s, &dual, &info));
            EXPECT_OK(fc_biorth_error(&phi, &dual, &err));
            EXPECT(err <= info.biorth_bound * (1.0 + 1e-9) + 1e-15);
            EXPECT(info.biorth_bound <= 1e-4);
            EXPECT(err > 1e-9);
            /* and the decay bound |c_k| ≤ Γ ρ^|k| holds coefficient by coefficient */
            for (int k = 0; k < info.ncoef; ++k) {
                EXPECT(fabs(info.coef[k]) <= info.gamma * pow(info.decay, abs(k - info.truncation)) * (1 + 1e-12));
            }
        }
    }
    /* box: the dual is the box itself */
    fc_filter1d dual;
    fc_dual_spec s = exact_spec(1e-13);
    fc_dual_info info;
    EXPECT_OK(fc_dual_design(FC_BASIS_BOX, &s, &dual, &info));
    EXPECT(info.truncation == 0 && dual.npieces == 1 && dual.coef[0][0] == 1.0);
    /* hat: c_k = √3·(√3 − 2)^|k| (inverse of the Gram sequence (1/6, 2/3, 1/6)) */
    EXPECT_OK(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info));
    EXPECT_NEAR(info.decay, 2.0 - sqrt(3.0), 1e-14);
    for (int k = 0; k < info.ncoef; ++k) {
        EXPECT_NEAR(info.coef[k], sqrt(3.0) * pow(sqrt(3.0) - 2.0, abs(k - info.truncation)), 1e-14);
    }
    EXPECT_NEAR(fc_filter_eval(&dual, 0.0), sqrt(3.0) + 2.0 * sqrt(3.0) * 0.0, 1e-13);
    s.tolerance = 0.0;
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_INVALID_ARGUMENT);
    s.tolerance = 1e-300;
    EXPECT(fc_dual_design(FC_BASIS_BSPLINE3, &s, &dual, &info) == FC_ERR_CAPACITY);
}

/* For every basis and generator degree/refinement: the smallest support with a compact dual; verify each. */
static void test_compact_table(void)
{
    printf("compact duals: smallest half-width S of a dual on [-S, S] (spline degree r, knots 1/q), (L2 norm)\n");
    printf("%-9s", "basis");
    for (int r = 0; r <= 3; ++r) {
        for (int q = 1; q <= 4; q *= 2) {
            printf("  r=%d,q=%d (L2) ", r, q);
        }
    }
    printf("\n");
    for (int b = 0; b < (int)FC_BASIS_COUNT_; ++b) {
        fc_filter1d phi;
        EXPECT_OK(fc_basis_filter((fc_basis_kind)b, &phi));
        printf("%-9s", fc_basis_name((fc_basis_kind)b));
        for (int r = 0; r <= 3; ++r) {
            for (int q = 1; q <= 4; q *= 2) {
                double found = 0.0, l2 = 0.0;
                for (int knots = 1; knots <= 16 * q && found == 0.0; ++knots) {
                    const double half = 0.5 * knots / q;
                    fc_dual_spec s = compact_spec(r, q, half, FC_DUAL_MIN_L2);
                    fc_filter1d dual;
                    fc_dual_info info;
                    fc_result rc = fc_dual_design((fc_basis_kind)b, &s, &dual, &info);
                    if (rc == FC_ERR_INVALID_ARGUMENT) {
                        continue; /* support too small for degree r */
                    }
                    EXPECT(rc == FC_OK || rc == FC_ERR_NO_SOLUTION);
                    if (rc != FC_OK) {
                        continue;
                    }
                    double err = 1.0;
                    EXPECT_OK(fc_biorth_error(&phi, &dual, &err));
                    EXPECT(err < 1e-9);
                    found = half;
                    l2 = info.l2_norm;
                }
                if (found > 0.0) {
                    printf("  %5.3g (%5.2f)", found, l2);
                } else {
                    printf("  %13s", "-");
                }
            }
        }
        printf("\n");
    }
}

static void test_compact_specifics(void)
{
    fc_filter1d phi, dual;
    fc_dual_info info;
    /* box is self-dual: r = 0, q = 1, S = ½ gives the box */
    fc_dual_spec s = compact_spec(0, 1, 0.5, FC_DUAL_MIN_L2);
    EXPECT_OK(fc_dual_design(FC_BASIS_BOX, &s, &dual, &info));
    EXPECT(dual.npieces == 1);
    EXPECT_NEAR(dual.coef[0][0], 1.0, 1e-15);
    /* a hat cannot be its own dual: r = 1, q = 1, S = 1 spans only the hat */
    s = compact_spec(1, 1, 1.0, FC_DUAL_MIN_L2);
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_NO_SOLUTION);
    EXPECT(info.biorth_bound > 1e-3);
    /* the bell's dual "twice as wide": piecewise quadratic on knots ½ over [−2, 2] */
    EXPECT_OK(fc_basis_filter(FC_BASIS_BELL, &phi));
    s = compact_spec(2, 2, 2.0, FC_DUAL_MIN_L2);
    fc_result rc = fc_dual_design(FC_BASIS_BELL, &s, &dual, &info);
    printf("bell dual r=2 q=2 S=2: rc=%d residual=%.2e L2=%.4f\n", rc, info.biorth_bound, info.l2_norm);
    /* objectives: both admissible; each optimal for its own criterion; both symmetric */
    for (int b = 1; b < (int)FC_BASIS_COUNT_; ++b) {
        EXPECT_OK(fc_basis_filter((fc_basis_kind)b, &phi));
        fc_dual_spec sl2 = compact_spec(2, 4, 3.0, FC_DUAL_MIN_L2), ssm = compact_spec(2, 4, 3.0, FC_DUAL_SMOOTH);
        fc_filter1d dl2, dsm;
        fc_dual_info il2, ism;
        EXPECT_OK(fc_dual_design((fc_basis_kind)b, &sl2, &dl2, &il2));
        EXPECT_OK(fc_dual_design((fc_basis_kind)b, &ssm, &dsm, &ism));
        double e1 = 1, e2 = 1;
        EXPECT_OK(fc_biorth_error(&phi, &dl2, &e1));
        EXPECT_OK(fc_biorth_error(&phi, &dsm, &e2));
        EXPECT(e1 < 1e-9 && e2 < 1e-9);
        EXPECT(il2.l2_norm <= ism.l2_norm * (1 + 1e-12));
        for (double x = 0.0; x < 3.0; x += 0.0625) {
            EXPECT_NEAR(fc_filter_eval(&dl2, x), fc_filter_eval(&dl2, -x), 1e-10);
            EXPECT_NEAR(fc_filter_eval(&dsm, x), fc_filter_eval(&dsm, -x), 1e-10);
        }
        /* curvature energy: second derivatives are piecewise constant; compare ∫(Φ′′)² via finite differences */
        double c_l2 = 0, c_sm = 0;
        const double hstep = 1e-3;
        for (double x = -3.0 + hstep; x < 3.0 - hstep; x += hstep) {
            double d2 =
                (fc_filter_eval(&dl2, x + hstep) - 2 * fc_filter_eval(&dl2, x) + fc_filter_eval(&dl2, x - hstep)) /
                (hstep * hstep);
            double e2s =
                (fc_filter_eval(&dsm, x + hstep) - 2 * fc_filter_eval(&dsm, x) + fc_filter_eval(&dsm, x - hstep)) /
                (hstep * hstep);
            c_l2 += d2 * d2 * hstep;
            c_sm += e2s * e2s * hstep;
        }
        EXPECT(c_sm < c_l2);
    }
    /* invalid specs */
    s = compact_spec(2, 2, 1.3, FC_DUAL_MIN_L2);
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_INVALID_ARGUMENT);
    s = compact_spec(3, 1, 1.0, FC_DUAL_MIN_L2);
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_INVALID_ARGUMENT);
    s = compact_spec(1, 0, 1.0, FC_DUAL_MIN_L2);
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_INVALID_ARGUMENT);
    s.kind = (fc_dual_kind)7;
    EXPECT(fc_dual_design(FC_BASIS_HAT, &s, &dual, &info) == FC_ERR_INVALID_ARGUMENT);
    EXPECT(fc_dual_design(FC_BASIS_HAT, NULL, &dual, &info) == FC_ERR_NULL_ARGUMENT);
}

int main(void)
{
    test_exact_duals();
    test_compact_table();
    test_compact_specifics();
    TEST_DONE();
}
