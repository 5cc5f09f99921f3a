/* photometry.h: validation, the flux of a uniform light field against an independent double integral, the
 * illuminance and the rays independent of the thread count, the rays' flux, directions and support, bad input.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/photometry.h"

enum { NX = 6, NY = 5, NB = 4, NA = 7 };

static float g_values[NX * NY * NB * NA], g_var[NX * NY * NB * NA];

static fc_lf_view field(void)
{
    for (int s = 0; s < NX * NY * NB * NA; ++s) {
        g_values[s] = 1.0f + 0.25f * (float)((s * 7919) % 13) / 13.0f;
        g_var[s] = 0.01f;
    }
    fc_lf_view v = {g_values, g_var, NX, NY, NB, NA, -1.0, -2.0, 0.5, 0.75, -0.3, -0.15, 0.1, 0.1};
    return v;
}

/* ∫∫ cos⁴θ da db over the slope box of the view, midpoint rule on a fine grid. */
static double cos4_over_box(const fc_lf_view *v)
{
    const double a0 = v->a0 - 0.5 * v->da, a1 = v->a0 + (v->na - 0.5) * v->da;
    const double b0 = v->b0 - 0.5 * v->db, b1 = v->b0 + (v->nb - 0.5) * v->db;
    const int n = 2000;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double a = a0 + (i + 0.5) * (a1 - a0) / n, b = b0 + (j + 0.5) * (b1 - b0) / n;
            const double q = 1.0 + a * a + b * b;
            sum += 1.0 / (q * q);
        }
    }
    return sum * (a1 - a0) * (b1 - b0) / ((double)n * n);
}

static void test_validation(void)
{
    fc_lf_view v = field();
    char err[128];
    EXPECT_EQ(fc_lf_validate(&v, err, sizeof err), FC_OK);
    v.da = 0.0;
    EXPECT_EQ(fc_lf_validate(&v, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "positive") != NULL);
    v = field();
    g_values[17] = NAN;
    EXPECT_EQ(fc_lf_validate(&v, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "NaN") != NULL);
    v = field();
    g_var[3] = -1.0f;
    EXPECT_EQ(fc_lf_validate(&v, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT_EQ(fc_lf_validate(NULL, err, sizeof err), FC_ERR_NULL_ARGUMENT);
}

static void test_flux_of_a_uniform_field(void)
{
    fc_lf_view v = field();
    for (int s = 0; s < NX * NY * NB * NA; ++s) {
        g_values[s] = 2.0f;
    }
    double flux = 0.0, var = 0.0, w[NB * NA];
    EXPECT_OK(fc_lf_flux(&v, &flux, &var, w));
    const double area = 1e-6 * (NX * v.dx) * (NY * v.dy); /* m²: every φ has mass one step */
    EXPECT_NEAR(flux / (2.0 * area * cos4_over_box(&v)), 1.0, 1e-6);
    double w_sum = 0.0, w2 = 0.0;
    for (int k = 0; k < NB * NA; ++k) {
        w_sum += w[k], w2 += w[k] * w[k];
    }
    EXPECT_NEAR(w_sum / cos4_over_box(&v), 1.0, 1e-6);
    EXPECT_NEAR(var / (0.01 * pow(1e-6 * v.dx * v.dy, 2) * NX * NY * w2), 1.0, 1e-6);
    v.variance = NULL;
    EXPECT_EQ(fc_lf_flux(&v, &flux, &var, NULL), FC_ERR_INVALID_ARGUMENT); /* a variance without variance */
}

static void test_illuminance_threads_and_bad_points(void)
{
    fc_lf_view v = field();
    const double pts[9] = {0.0, 0.0, -5.0, 0.3, -0.2, -12.0, 1.0, 1.0, -3.0};
    const double n[3] = {0.0, 0.0, 1.0};
    double e1[3], v1[3], e3[3], v3[3];
    EXPECT_OK(fc_lf_illuminance(&v, pts, 3, n, 3, 1, e1, v1));
    EXPECT_OK(fc_lf_illuminance(&v, pts, 3, n, 3, 3, e3, v3));
    for (int k = 0; k < 3; ++k) {
        EXPECT(e1[k] == e3[k] && v1[k] == v3[k]);
        EXPECT(e1[k] > 0.0 && v1[k] > 0.0);
    }
    const double behind[3] = {0.0, 0.0, 0.5};
    EXPECT_EQ(fc_lf_illuminance(&v, behind, 1, n, 1, 1, e1, NULL), FC_ERR_INVALID_ARGUMENT);
    const double away[3] = {0.0, 0.0, -1.0};
    EXPECT_OK(fc_lf_illuminance(&v, pts, 1, away, 1, 1, e1, NULL)); /* the back face receives nothing */
    EXPECT(e1[0] == 0.0);
    EXPECT_EQ(fc_lf_illuminance(&v, pts, 1, n, 0, 1, e1, NULL), FC_ERR_INVALID_ARGUMENT);
}

static void test_rays(void)
{
    fc_lf_view v = field();
    enum { N = 20000 };
    float *r1 = malloc(sizeof(float) * 7 * N), *r2 = malloc(sizeof(float) * 7 * N);
    double total = 0.0, total2 = 0.0, negative = 1.0, flux = 0.0;
    EXPECT(r1 && r2);
    if (!r1 || !r2) {
        return;
    }
    EXPECT_OK(fc_lf_sample_rays(&v, N, 42, 0.0, 1, r1, &total, &negative));
    EXPECT_OK(fc_lf_sample_rays(&v, N, 42, 0.0, 4, r2, &total2, NULL));
    EXPECT(memcmp(r1, r2, sizeof(float) * 7 * N) == 0); /* the same rays whatever the thread count */
    EXPECT_OK(fc_lf_flux(&v, &flux, NULL, NULL));
    EXPECT_NEAR(total / flux, 1.0, 1e-12);
    EXPECT(negative == 0.0);
    double sum = 0.0;
    int outside = 0;
    for (int k = 0; k < N; ++k) {
        const float *p = &r1[7 * k];
        sum += p[6];
        EXPECT_NEAR(p[3] * p[3] + p[4] * p[4] + p[5] * p[5], 1.0, 1e-6);
        const double a = -p[3] / p[5], b = -p[4] / p[5];
        outside += p[0] < v.x0 - 0.5 * v.dx || p[0] > v.x0 + (NX - 0.5) * v.dx || p[2] != 0.0f ||
                   a < v.a0 - 0.5 * v.da - 1e-6 || a > v.a0 + (NA - 0.5) * v.da + 1e-6 ||
                   b < v.b0 - 0.5 * v.db - 1e-6 || b > v.b0 + (NB - 0.5) * v.db + 1e-6;
    }
    EXPECT_EQ(outside, 0);
    EXPECT_NEAR(sum / flux, 1.0, 1e-6);                                 /* flux conserved */
    EXPECT_OK(fc_lf_sample_rays(&v, N, 42, 4.0, 2, r2, &total2, NULL)); /* moved back to z = 4 along the rays */
    EXPECT(r2[2] == 4.0f);
    EXPECT_NEAR(r2[0] - (r1[0] + 4.0 * r1[3] / r1[5]), 0.0, 1e-4);
    EXPECT_EQ(fc_lf_sample_rays(&v, 0, 1, 0.0, 1, r1, &total, NULL), FC_ERR_INVALID_ARGUMENT);
    for (int s = 0; s < NX * NY * NB * NA; ++s) {
        g_values[s] = -1.0f;
    }
    EXPECT_EQ(fc_lf_sample_rays(&v, 10, 1, 0.0, 1, r1, &total, NULL), FC_ERR_INVALID_ARGUMENT);
    free(r1);
    free(r2);
}

int main(void)
{
    test_validation();
    test_flux_of_a_uniform_field();
    test_illuminance_threads_and_bad_points();
    test_rays();
    TEST_DONE();
}
