/* The merge and the calibration against the simulated camera's sensor model (filtercam/sensor_model.h): an
 * irradiance spanning five decades exposed as a bracket; the merge with the sensor's true parameters matches the
 * truth within the predicted σ over 131072 pixels, and a calibration fitted from the sensor's own dark and flat
 * frames recovers its gain, read noise, PRNU and defects and gives the same merge to within its own precision.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/hdr.h"
#include "filtercam/sensor_model.h"

#define W      512
#define H      256
#define N      (W * H)
#define FRAMES 5

static double irr_wm2[N], dark_field[N], flat_field[N];
static float phi_true[N];
static uint16_t raw[FRAMES][N];
static double times[FRAMES];

static double predicted_var(const fc_calibration *c, size_t j)
{
    const double ga = c->gain * c->flat[j], r2 = c->read_noise * c->read_noise;
    double sum = 0;
    for (int i = 0; i < FRAMES; ++i) {
        const double sig = times[i] * (ga * phi_true[j] + c->dark_rate[j]), var = c->gain * sig + r2;
        if (raw[i][j] < c->saturation && c->saturation - c->black[j] - sig > 3.0 * sqrt(var)) {
            sum += (ga * times[i]) * (ga * times[i]) / var;
        }
    }
    return 1.0 / sum;
}

static void residuals(const fc_calibration *cal, const float *irr, double *mean, double *var, size_t *n)
{
    double s = 0, s2 = 0;
    *n = 0;
    for (size_t j = 0; j < N; ++j) {
        if (cal->defect[j]) {
            continue;
        }
        const double r = (irr[j] - phi_true[j]) / sqrt(predicted_var(cal, j));
        s += r;
        s2 += r * r;
        (*n)++;
    }
    *mean = s / (double)*n;
    *var = s2 / (double)*n - *mean * *mean;
}

/* Dark frames (zero irradiance) at three exposures and flat frames at four levels, from the same sensor. */
static void fit_calibration(const fc_sensor *s, const fc_calibration *truth, fc_calibration *cal)
{
    const fc_sensor_model *m = fc_sensor_get_model(s);
    EXPECT_OK(fc_calibration_init(cal, W, H, 0.0));
    enum { DARKS = 20, FLATS = 16 };
    uint16_t *buf = malloc((size_t)(DARKS + FLATS + 1) * N * sizeof *buf);
    fc_calib_frame darks[DARKS], flats[FLATS];
    const double dt[3] = {1e-3, 0.5, 1.0};
    uint64_t frame = 1000;
    for (int k = 0; k < DARKS; ++k) {
        const double t = dt[k < 8 ? 0 : 1 + (k % 2)];
        EXPECT_OK(fc_sensor_expose(s, dark_field, N, t * 1e6, 1.0, frame++, buf + (size_t)k * N, N));
        darks[k] = (fc_calib_frame){.data = buf + (size_t)k * N, .stride = W, .exposure_s = t};
    }
    char err[200] = "";
    EXPECT_OK(fc_calibration_fit_dark(cal, darks, DARKS, 8.0, err, sizeof err));
    uint16_t *over = buf + (size_t)(DARKS + FLATS) * N;
    EXPECT_OK(fc_sensor_expose(s, flat_field, N, 2e5, 1.0, frame++, over, N));
    fc_calib_frame of = {.data = over, .stride = W, .exposure_s = 0.2};
    EXPECT_OK(fc_calibration_fit_saturation(cal, &of, 4.0 * truth->read_noise, err, sizeof err));
    /* flat_field gives 1e5 e-/s: 1000 .. 8000 electrons below the full well of 10000. */
    const double ft[4] = {0.01, 0.03, 0.05, 0.08};
    for (int k = 0; k < FLATS; ++k) {
        const double t = ft[k / 4];
        EXPECT_OK(fc_sensor_expose(s, flat_field, N, t * 1e6, 1.0, frame++, buf + (size_t)(DARKS + k) * N, N));
        flats[k] = (fc_calib_frame){.data = buf + (size_t)(DARKS + k) * N, .stride = W, .exposure_s = t};
    }
    fc_linearity lin;
    EXPECT_OK(fc_calibration_fit_flat(cal, flats, FLATS, 0.5, &lin, err, sizeof err));
    fprintf(stderr,
            "fitted: gain %.4f (truth %.4f), read noise %.3f DN (truth %.3f), saturation %.0f, "
            "linearity %.2g\n",
            cal->gain, m->conversion_dn_per_e, cal->read_noise, truth->read_noise, cal->saturation,
            lin.max_rel_deviation);
    EXPECT_NEAR(cal->gain, m->conversion_dn_per_e, 0.02 * m->conversion_dn_per_e);
    EXPECT_NEAR(cal->read_noise, truth->read_noise, 0.05 * truth->read_noise);
    EXPECT(lin.max_rel_deviation < 0.01);
    /* PRNU: the fitted flat tracks the true response (relative σ of the difference ≪ the PRNU of 1 %). */
    double d2 = 0;
    size_t good = 0, missed = 0;
    for (size_t j = 0; j < N; ++j) {
        if (truth->defect[j] && !cal->defect[j]) {
            missed++;
        }
        if (cal->defect[j] || truth->defect[j]) {
            continue;
        }
        const double d = cal->flat[j] - truth->flat[j];
        d2 += d * d;
        good++;
    }
    /* The flat's own noise: 4 frames of 8000 electrons at the brightest level, relative 1/√(4·8000). */
    const double flat_noise = 1.0 / sqrt(4 * 8000.0);
    fprintf(stderr, "fitted flat: rms error %.2g (its shot noise %.2g, PRNU 0.01); defects missed %zu\n",
            sqrt(d2 / (double)good), flat_noise, missed);
    EXPECT(sqrt(d2 / (double)good) < 1.15 * flat_noise);
    EXPECT_EQ(missed, 0);
    free(buf);
}

int main(void)
{
    fc_sensor_model m;
    EXPECT_OK(fc_sensor_model_default(&m));
    m.width = W;
    m.height = H;
    m.seed = 77;
    m.hot_fraction = 1e-4;
    m.dead_fraction = 1e-4;
    fc_sensor *s = NULL;
    char err[200] = "";
    EXPECT_OK(fc_sensor_create(&m, &s, err, sizeof err));
    if (!s) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    const double epw = fc_sensor_electrons_per_wm2(&m);
    uint64_t seed = 5;
    for (size_t j = 0; j < N; ++j) {
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        const double u = (double)(seed >> 11) * 0x1.0p-53;
        phi_true[j] = (float)pow(10.0, 2.5 + 4.5 * u); /* e-/s */
        irr_wm2[j] = phi_true[j] / epw;
        phi_true[j] = (float)(irr_wm2[j] * epw);
        dark_field[j] = 0.0;
        flat_field[j] = 1e5 / epw;
    }
    for (int i = 0; i < FRAMES; ++i) {
        times[i] = 5e-4 * pow(8.0, i);
        EXPECT_OK(fc_sensor_expose(s, irr_wm2, N, times[i] * 1e6, 1.0, (uint64_t)i, raw[i], N));
    }
    fc_hdr_frame f[FRAMES];
    for (int i = 0; i < FRAMES; ++i) {
        f[i] = (fc_hdr_frame){.data = raw[i], .stride = W, .exposure_s = times[i]};
    }

    fc_calibration truth, fitted;
    EXPECT_OK(fc_sensor_calibration(s, 1.0, &truth));
    static float irr[N], var[N];
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    opt.threads = 2;
    fc_hdr_stats st;
    EXPECT_OK(fc_hdr_merge(&truth, f, FRAMES, &opt, irr, var, W, &st, err, sizeof err));
    double mean, variance;
    size_t n;
    residuals(&truth, irr, &mean, &variance, &n);
    fprintf(stderr, "sim sensor, true calibration: %zu pixels, residual mean %.4f, variance %.4f; %llu defective\n", n,
            mean, variance, (unsigned long long)st.defective);
    EXPECT(n >= 100000);
    EXPECT_NEAR(mean, 0.0, 0.01);
    EXPECT_NEAR(variance, 1.0, 0.05);
    EXPECT_EQ(st.saturated, 0);

    fit_calibration(s, &truth, &fitted);
    static float irr_fit[N];
    EXPECT_OK(fc_hdr_merge(&fitted, f, FRAMES, &opt, irr_fit, NULL, W, NULL, err, sizeof err));
    /* With the fitted calibration the merge differs from the truth's by the calibration's precision only. */
    double rel2 = 0;
    size_t cnt = 0;
    for (size_t j = 0; j < N; ++j) {
        if (fitted.defect[j] || truth.defect[j]) {
            continue;
        }
        const double d = (irr_fit[j] - irr[j]) / irr[j];
        rel2 += d * d;
        cnt++;
    }
    /* Expected: the flat's noise and the gain's error, both relative. */
    const double gain_err = fitted.gain / truth.gain - 1, flat_noise = 1.0 / sqrt(4 * 8000.0);
    const double expect_rel = sqrt(flat_noise * flat_noise + gain_err * gain_err);
    fprintf(stderr, "merge with the fitted calibration vs the true one: rms relative difference %.2g (expected %.2g)\n",
            sqrt(rel2 / (double)cnt), expect_rel);
    EXPECT(sqrt(rel2 / (double)cnt) < 1.2 * expect_rel);
    fc_calibration_free(&truth);
    fc_calibration_free(&fitted);
    fc_sensor_destroy(s);
    TEST_DONE();
}
