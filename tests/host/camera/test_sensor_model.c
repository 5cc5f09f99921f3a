/* The sensor model against its equations (filtercam/sensor_model.h): photon conversion, Poisson statistics in both
 * sampling regimes, read noise, dark current ∝ exposure, full well, ADC clipping, PRNU/DSNU patterns, hot and dead
 * pixels, the non-linear response, and bit-identical frames for a seed whatever the thread count.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/sensor_model.h"

enum { W = 400, H = 300, N = W * H }; /* 1.2e5 pixels */

#define PLANCK      6.62607015e-34
#define LIGHT_SPEED 299792458.0

/* A model without fixed patterns, defects or dark current (each test turns on what it checks). */
static fc_sensor_model plain(void)
{
    fc_sensor_model m;
    fc_sensor_model_default(&m);
    m.width = W;
    m.height = H;
    m.prnu = m.dsnu = 0;
    m.dark_current_e_s = 0;
    m.hot_fraction = m.dead_fraction = 0;
    m.read_noise_e = 0;
    m.conversion_dn_per_e = 1;
    m.black_level_dn = 100;
    m.adc_bits = 16;
    m.full_well_e = 60000;
    return m;
}

/* The irradiance (W/m²) that gives `electrons` mean photo-electrons per pixel in exposure_us. */
static double irradiance_for(const fc_sensor_model *m, double electrons, double exposure_us)
{
    const double photons_per_w_m2 =
        m->pitch_x_mm * m->pitch_y_mm * 1e-6 * exposure_us * 1e-6 * (m->wavelength_nm * 1e-9) / (PLANCK * LIGHT_SPEED);
    return electrons / (m->quantum_efficiency * photons_per_w_m2);
}

static uint16_t *expose(const fc_sensor_model *m, double e, double exposure_us, double gain, uint64_t frame)
{
    fc_sensor *s = NULL;
    EXPECT_OK(fc_sensor_create(m, &s, NULL, 0));
    double *irr = malloc(N * sizeof *irr);
    uint16_t *out = malloc(N * sizeof *out);
    if (!s || !irr || !out) {
        abort();
    }
    for (size_t i = 0; i < N; i++) {
        irr[i] = e;
    }
    EXPECT_OK(fc_sensor_expose(s, irr, N, exposure_us, gain, frame, out, N));
    free(irr);
    fc_sensor_destroy(s);
    return out;
}

static void moments(const uint16_t *v, double offset, double *mean, double *var)
{
    double s = 0, s2 = 0;
    for (size_t i = 0; i < N; i++) {
        s += v[i] - offset;
    }
    *mean = s / N;
    for (size_t i = 0; i < N; i++) {
        s2 += (v[i] - offset - *mean) * (v[i] - offset - *mean);
    }
    *var = s2 / (N - 1);
}

/* Mean within 5 standard errors, variance within 5 of its standard errors (Gaussian approximation). */
static void expect_moments(const uint16_t *v, double offset, double want_mean, double want_var)
{
    double mean, var;
    moments(v, offset, &mean, &var);
    EXPECT_NEAR(mean, want_mean, 5 * sqrt(want_var / N) + 1e-9);
    EXPECT_NEAR(var, want_var, 5 * want_var * sqrt(2.0 / N) + 1e-9);
}

static void test_poisson_regimes(void)
{
    fc_sensor_model m = plain();
    /* K = 1, no read noise, integer black: DN − black is the electron count, Poisson(μ). */
    const double mus[] = {0.7, 3.0, 9.5, 10.5, 40.0, 2500.0};
    for (size_t k = 0; k < sizeof mus / sizeof mus[0]; k++) {
        uint16_t *v = expose(&m, irradiance_for(&m, mus[k], 1000), 1000, 1, 0);
        expect_moments(v, m.black_level_dn, mus[k], mus[k]);
        free(v);
    }
}

static void test_gain_read_noise_and_quantisation(void)
{
    fc_sensor_model m = plain();
    m.conversion_dn_per_e = 0.25;
    m.read_noise_e = 6.0;
    const double mu = 400, gain = 2.0, k = m.conversion_dn_per_e * gain;
    uint16_t *v = expose(&m, irradiance_for(&m, mu, 500), 500, gain, 3);
    /* var = (K·G)²·(μ + σ_r²) + 1/12 (rounding to integer DN). */
    expect_moments(v, m.black_level_dn, k * mu, k * k * (mu + 36.0) + 1.0 / 12);
    free(v);
}

/* Read noise alone: Gaussian with σ_read (variance, and the fourth standardised moment 3 of a normal law, whose
 * standard error is √(96/N)); a few samples beyond 4σ (two-sided rate 6.3e-5) show the tail is drawn. */
static void test_read_noise_is_gaussian(void)
{
    fc_sensor_model m = plain();
    m.read_noise_e = 50;
    m.black_level_dn = 1000;
    uint16_t *v = expose(&m, 0.0, 1000, 1, 2);
    expect_moments(v, 1000, 0, 2500 + 1.0 / 12);
    double m2 = 0, m4 = 0;
    size_t beyond = 0;
    for (size_t i = 0; i < N; i++) {
        const double d = v[i] - 1000.0;
        m2 += d * d;
        m4 += d * d * d * d;
        beyond += fabs(d) > 200;
    }
    m2 /= N;
    m4 /= N;
    EXPECT_NEAR(m4 / (m2 * m2), 3.0, 5 * sqrt(96.0 / N));
    EXPECT_NEAR((double)beyond, 6.334e-5 * N, 5 * sqrt(6.334e-5 * N));
    free(v);
}

static void test_dark_current_scales_with_exposure(void)
{
    fc_sensor_model m = plain();
    m.dark_current_e_s = 2000;
    for (double t_us = 1000; t_us <= 8000; t_us *= 2) {
        uint16_t *v = expose(&m, 0.0, t_us, 1, 1);
        const double mu = 2000 * t_us * 1e-6;
        expect_moments(v, m.black_level_dn, mu, mu);
        free(v);
    }
}

static void test_saturation(void)
{
    fc_sensor_model m = plain();
    m.full_well_e = 5000;
    uint16_t *v = expose(&m, irradiance_for(&m, 1e6, 1000), 1000, 1, 0);
    int all = 1;
    for (size_t i = 0; i < N; i++) {
        all &= v[i] == 5100; /* black + K·full well */
    }
    EXPECT(all);
    free(v);
    m.adc_bits = 12; /* now the ADC clips first: 4095 */
    v = expose(&m, irradiance_for(&m, 1e6, 1000), 1000, 1, 0);
    all = 1;
    for (size_t i = 0; i < N; i++) {
        all &= v[i] == 4095;
    }
    EXPECT(all);
    free(v);
}

static double stddev(const double *v, size_t n, double *mean_out)
{
    double s = 0, s2 = 0;
    for (size_t i = 0; i < n; i++) {
        s += v[i];
    }
    const double mean = s / (double)n;
    for (size_t i = 0; i < n; i++) {
        s2 += (v[i] - mean) * (v[i] - mean);
    }
    *mean_out = mean;
    return sqrt(s2 / (double)(n - 1));
}

static void test_patterns_and_defects(void)
{
    fc_sensor_model m = plain();
    m.prnu = 0.02;
    m.dsnu = 0.3;
    m.dark_current_e_s = 50;
    m.hot_fraction = 1e-3;
    m.dead_fraction = 2e-3;
    m.hot_dark_e_s = 1e5;
    fc_sensor *s = NULL;
    EXPECT_OK(fc_sensor_create(&m, &s, NULL, 0));
    if (!s) {
        return;
    }
    const double *resp = fc_sensor_response_map(s), *dark = fc_sensor_dark_map(s);
    const uint8_t *def = fc_sensor_defect_map(s);
    size_t hot = 0, dead = 0, ok = 0;
    double *r_ok = malloc(N * sizeof *r_ok), *d_ok = malloc(N * sizeof *d_ok);
    if (!r_ok || !d_ok) {
        abort();
    }
    for (size_t i = 0; i < N; i++) {
        hot += def[i] == FC_PIXEL_HOT;
        dead += def[i] == FC_PIXEL_DEAD;
        if (def[i] == FC_PIXEL_DEAD) {
            EXPECT(resp[i] == 0);
        }
        if (def[i] == FC_PIXEL_HOT) {
            EXPECT(dark[i] == 1e5);
        }
        if (def[i] == FC_PIXEL_OK) {
            r_ok[ok] = resp[i];
            d_ok[ok] = dark[i];
            ok++;
        }
    }
    /* Binomial counts within 5 σ. */
    EXPECT_NEAR((double)hot, 1e-3 * N, 5 * sqrt(1e-3 * N));
    EXPECT_NEAR((double)dead, 2e-3 * N, 5 * sqrt(2e-3 * N));
    double mean;
    EXPECT_NEAR(stddev(r_ok, ok, &mean), 0.02, 0.02 * 5 * sqrt(2.0 / ok));
    EXPECT_NEAR(mean, 1.0, 5 * 0.02 / sqrt(ok));
    EXPECT_NEAR(stddev(d_ok, ok, &mean), 0.3 * 50, 0.3 * 50 * 5 * sqrt(2.0 / ok));
    EXPECT_NEAR(mean, 50, 5 * 15 / sqrt(ok));
    /* Dead pixels read the black level whatever the light; hot ones fill up in the dark. */
    double *irr = malloc(N * sizeof *irr);
    uint16_t *out = malloc(N * sizeof *out);
    if (!irr || !out) {
        abort();
    }
    for (size_t i = 0; i < N; i++) {
        irr[i] = irradiance_for(&m, 1000, 10000);
    }
    EXPECT_OK(fc_sensor_expose(s, irr, N, 10000, 1, 0, out, N));
    int dead_black = 1;
    for (size_t i = 0; i < N; i++) {
        if (def[i] == FC_PIXEL_DEAD) {
            dead_black &= out[i] == 100;
        }
    }
    EXPECT(dead_black);
    for (size_t i = 0; i < N; i++) {
        irr[i] = 0;
    }
    EXPECT_OK(fc_sensor_expose(s, irr, N, 10000, 1, 0, out, N));
    double hot_sum = 0;
    for (size_t i = 0; i < N; i++) {
        if (def[i] == FC_PIXEL_HOT) {
            hot_sum += out[i] - 100;
        }
    }
    EXPECT_NEAR(hot_sum / (double)hot, 1e5 * 0.01, 5 * sqrt(1e3 / (double)hot)); /* D_hot·t */
    /* A fixed pattern: PRNU modulates the signal pixel by pixel (correlation with the response map). */
    for (size_t i = 0; i < N; i++) {
        irr[i] = irradiance_for(&m, 20000, 10000);
    }
    EXPECT_OK(fc_sensor_expose(s, irr, N, 10000, 1, 0, out, N));
    double sxy = 0, sxx = 0, syy = 0, mx = 0, my = 0;
    size_t n = 0;
    for (size_t i = 0; i < N; i++) {
        if (def[i] == FC_PIXEL_OK) {
            mx += resp[i];
            my += out[i];
            n++;
        }
    }
    mx /= (double)n;
    my /= (double)n;
    for (size_t i = 0; i < N; i++) {
        if (def[i] == FC_PIXEL_OK) {
            sxy += (resp[i] - mx) * (out[i] - my);
            sxx += (resp[i] - mx) * (resp[i] - mx);
            syy += (out[i] - my) * (out[i] - my);
        }
    }
    /* Signal σ from PRNU 400 e⁻ vs shot noise 141 e⁻: correlation 400/√(400² + 141² + dark) ≈ 0.94. */
    EXPECT(sxy / sqrt(sxx * syy) > 0.9);
    free(irr);
    free(out);
    free(r_ok);
    free(d_ok);
    fc_sensor_destroy(s);
}

static void test_nonlinear_response(void)
{
    fc_sensor_model m = plain();
    m.gamma = 0.8;
    m.black_level_dn = 0;
    const double mu = 20000, w = 65535;
    uint16_t *v = expose(&m, irradiance_for(&m, mu, 1000), 1000, 1, 0);
    double mean, var;
    moments(v, 0, &mean, &var);
    /* E[W(n/W)^γ] ≈ W(μ/W)^γ·(1 + γ(γ−1)/(2μ)) (a 0.1 DN correction here); the mean's standard error is
     * γ(μ/W)^(γ−1)·√μ/√N ≈ 0.41 DN: within 5 of them. */
    EXPECT_NEAR(mean, w * pow(mu / w, 0.8), 2.1);
    free(v);
}

static void test_bit_identical(void)
{
    fc_sensor_model m;
    fc_sensor_model_default(&m);
    m.width = W;
    m.height = H;
    uint16_t *a = expose(&m, 0.02, 3000, 1.5, 7);
    m.threads = 4;
    uint16_t *b = expose(&m, 0.02, 3000, 1.5, 7);
    EXPECT(memcmp(a, b, N * sizeof *a) == 0);
    uint16_t *c = expose(&m, 0.02, 3000, 1.5, 8);
    EXPECT(memcmp(a, c, N * sizeof *a) != 0);
    m.seed = 2;
    uint16_t *d = expose(&m, 0.02, 3000, 1.5, 7);
    EXPECT(memcmp(a, d, N * sizeof *a) != 0);
    free(a);
    free(b);
    free(c);
    free(d);
}

static void test_bad_input(void)
{
    fc_sensor_model m = plain();
    char err[160] = "";
    m.quantum_efficiency = 1.5;
    fc_sensor *s = NULL;
    EXPECT_EQ(fc_sensor_create(&m, &s, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "quantum_efficiency") != NULL);
    m = plain();
    m.black_level_dn = 70000;
    EXPECT_EQ(fc_sensor_model_validate(&m, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "black_level_dn") != NULL);
    m = plain();
    m.width = m.height = 2;
    EXPECT_OK(fc_sensor_create(&m, &s, NULL, 0));
    double irr[4] = {1, 2, -1, 0};
    uint16_t out[4];
    EXPECT_EQ(fc_sensor_expose(s, irr, 4, 1000, 1, 0, out, 4), FC_ERR_INVALID_ARGUMENT);
    irr[2] = NAN;
    EXPECT_EQ(fc_sensor_expose(s, irr, 4, 1000, 1, 0, out, 4), FC_ERR_INVALID_ARGUMENT);
    EXPECT_EQ(fc_sensor_expose(s, irr, 3, 1000, 1, 0, out, 4), FC_ERR_CAPACITY);
    fc_sensor_destroy(s);
}

int main(void)
{
    test_poisson_regimes();
    test_gain_read_noise_and_quantisation();
    test_read_noise_is_gaussian();
    test_dark_current_scales_with_exposure();
    test_saturation();
    test_patterns_and_defects();
    test_nonlinear_response();
    test_bit_identical();
    test_bad_input();
    TEST_DONE();
}
