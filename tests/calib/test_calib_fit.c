/* Calibration fits against the tests' seeded sensor model (tests/common/sensor_model.h): injected DSNU, dark
 * current, PRNU, hot and dead pixels are recovered, the gain, read noise, saturation and linearity measured, and
 * applying the calibration removes the injected patterns to within the noise.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/calib.h"
#include "sensor_model.h"

#define W     256
#define H     256
#define N     (W * H)
#define HOT   20
#define DEAD  15
#define NOISY 10
#define MAXF  48

static float black[N], dark_e[N], flat[N], phi_dark[N], phi_flat[N];
static uint8_t is_hot[N], is_dead[N], is_noisy[N];
static uint16_t frames[MAXF][N];

static void make_sensor(sm_sensor *sn, uint64_t *seed)
{
    for (size_t j = 0; j < N; ++j) {
        black[j] = (float)(256.0 + 8.0 * sm_gauss(seed));
        dark_e[j] = (float)(5.0 + 10.0 * sm_unit(seed));
        flat[j] = (float)(1.0 + 0.02 * sm_gauss(seed));
        phi_dark[j] = 0.0f;
        phi_flat[j] = 1e5f;
    }
    for (int k = 0; k < HOT; ++k) {
        const size_t j = (size_t)(sm_next(seed) % N);
        is_hot[j] = 1;
        dark_e[j] = 2000.0f;
    }
    for (int k = 0; k < DEAD; ++k) {
        const size_t j = (size_t)(sm_next(seed) % N);
        if (is_hot[j]) {
            continue;
        }
        is_dead[j] = 1;
        flat[j] = 0.2f;
    }
    for (int k = 0; k < NOISY; ++k) {
        const size_t j = (size_t)(sm_next(seed) % N);
        if (!is_hot[j] && !is_dead[j]) {
            is_noisy[j] = 1;
        }
    }
    *sn = (sm_sensor){.width = W,
                      .height = H,
                      .gain = 2.0,
                      .read_noise = 3.0,
                      .full_well = 30000,
                      .black = black,
                      .dark_e = dark_e,
                      .flat = flat,
                      .noisy = is_noisy,
                      .noisy_sigma = 40.0};
}

/* Least-squares slope of residual on (pattern − mean pattern) over good pixels: 0 once the pattern is removed. */
static double pattern_slope(const float *res, const float *pattern, const uint8_t *defect)
{
    double mp = 0, mr = 0;
    size_t n = 0;
    for (size_t j = 0; j < N; ++j) {
        if (!defect[j]) {
            mp += pattern[j];
            mr += res[j];
            n++;
        }
    }
    mp /= (double)n;
    mr /= (double)n;
    double spr = 0, spp = 0;
    for (size_t j = 0; j < N; ++j) {
        if (!defect[j]) {
            spr += (pattern[j] - mp) * (res[j] - mr);
            spp += (pattern[j] - mp) * (pattern[j] - mp);
        }
    }
    return spr / spp;
}

int main(void)
{
    uint64_t seed = 2024;
    sm_sensor sn;
    make_sensor(&sn, &seed);
    fc_calibration cal;
    EXPECT_OK(fc_calibration_init(&cal, W, H, 0.0));
    char err[200] = "";

    /* Dark series: 8 frames at 1 ms (read noise, noisy pixels), 4 each at 0.1, 0.5 and 1 s. */
    fc_calib_frame darks[20];
    uint32_t nd = 0;
    const double dark_t[4] = {1e-3, 0.1, 0.5, 1.0};
    for (int l = 0; l < 4; ++l) {
        for (int k = 0; k < (l == 0 ? 8 : 4); ++k) {
            sm_frame(&sn, phi_dark, dark_t[l], &seed, frames[nd]);
            darks[nd] = (fc_calib_frame){.data = frames[nd], .stride = W, .exposure_s = dark_t[l]};
            nd++;
        }
    }
    EXPECT_OK(fc_calibration_fit_dark(&cal, darks, nd, 8.0, err, sizeof err));
    EXPECT_NEAR(cal.read_noise, sqrt(9.0 + 1.0 / 12.0), 0.03 * 3.0);

    /* Flat series: pairs at 1000 .. 20000 electrons, and one level beyond full well (excluded). */
    fc_calib_frame flats[20];
    uint32_t nf = 0;
    const double flat_t[5] = {0.01, 0.05, 0.1, 0.2, 0.4};
    for (int l = 0; l < 5; ++l) {
        for (int k = 0; k < 4; ++k) {
            sm_frame(&sn, phi_flat, flat_t[l], &seed, frames[nd + nf]);
            flats[nf] = (fc_calib_frame){.data = frames[nd + nf], .stride = W, .exposure_s = flat_t[l]};
            nf++;
        }
    }
    /* Saturation first (the flat fit needs it to skip saturated levels): an overexposed frame. */
    uint16_t *over = frames[nd + nf];
    sm_frame(&sn, phi_flat, 2.0, &seed, over);
    fc_calib_frame of = {.data = over, .stride = W, .exposure_s = 2.0};
    EXPECT_OK(fc_calibration_fit_saturation(&cal, &of, 100.0, err, sizeof err));
    EXPECT(cal.saturation < 256 - 3 * 8 + 60000 - 100 + 1 && cal.saturation > 59000);

    fc_linearity lin;
    EXPECT_OK(fc_calibration_fit_flat(&cal, flats, nf, 0.5, &lin, err, sizeof err));
    EXPECT_NEAR(cal.gain, 2.0, 0.03 * 2.0);
    EXPECT_EQ(lin.levels, 4);
    EXPECT(lin.max_rel_deviation < 0.005);
    EXPECT_NEAR(lin.slope_dn_per_s, 2.0 * 1e5, 0.01 * 2e5);

    /* Defects: exactly the injected hot, dead and noisy pixels (8 frames at the shortest dark classify noise). */
    size_t hot_found = 0, dead_found = 0, noisy_found = 0, false_defects = 0;
    for (size_t j = 0; j < N; ++j) {
        if (is_hot[j]) {
            hot_found += (cal.defect[j] & FC_DEFECT_HOT) != 0;
        } else if (is_dead[j]) {
            dead_found += (cal.defect[j] & FC_DEFECT_DEAD) != 0;
        } else if (is_noisy[j]) {
            noisy_found += (cal.defect[j] & FC_DEFECT_NOISY) != 0;
        } else {
            false_defects += cal.defect[j] != 0;
        }
    }
    size_t hot_n = 0, dead_n = 0, noisy_n = 0;
    for (size_t j = 0; j < N; ++j) {
        hot_n += is_hot[j];
        dead_n += is_dead[j];
        noisy_n += is_noisy[j];
    }
    EXPECT_EQ(hot_found, hot_n);
    EXPECT_EQ(dead_found, dead_n);
    EXPECT_EQ(noisy_found, noisy_n);
    EXPECT(noisy_n > 0);
    EXPECT(false_defects <= 2);

    /* Apply to a new flat frame at 15000 e-: the PRNU pattern is gone, the residual is the predicted noise. */
    uint16_t *test = frames[nd + nf + 1];
    const double tt = 0.15;
    sm_frame(&sn, phi_flat, tt, &seed, test);
    static float out[N], res[N], raw_only[N];
    EXPECT_OK(fc_calibration_apply(&cal, test, W, tt, out, W));
    double sum = 0, sum2 = 0;
    size_t good = 0;
    for (size_t j = 0; j < N; ++j) {
        raw_only[j] = (float)((test[j] - 256.0) / (2.0 * tt));
        if (cal.defect[j]) {
            EXPECT(isnan(out[j]));
            continue;
        }
        res[j] = out[j] - 1e5f;
        sum += res[j];
        sum2 += (double)res[j] * res[j];
        good++;
    }
    const double mean = sum / (double)good, var = sum2 / (double)good - mean * mean;
    /* Relative variance: one frame's shot + read noise, plus the flat field's own from its 4 frames at 20000 e-. */
    const double e_test = 1e5 * tt, e_flat = 4 * 1e5 * 0.2;
    const double rel_pred = (e_test + (9.0 + 1.0 / 12) / 4.0) / (e_test * e_test) + 1.0 / e_flat;
    fprintf(stderr, "flat residual: mean %.3g e-/s, variance / predicted %.3f, slope on PRNU %.4f (raw %.3f)\n", mean,
            var / (rel_pred * 1e10), pattern_slope(res, flat, cal.defect) / 1e5,
            pattern_slope(raw_only, flat, cal.defect) / 1e5);
    EXPECT(fabs(mean) < 0.015 * 1e5); /* the absolute scale is the photon-transfer gain (±1 %) */
    EXPECT_NEAR(var / (rel_pred * 1e10), 1.0, 0.1);
    EXPECT(fabs(pattern_slope(res, flat, cal.defect)) < 0.03 * 1e5);
    EXPECT(pattern_slope(raw_only, flat, cal.defect) > 0.8 * 1e5); /* the control: the pattern was there */

    /* A dark frame at 0.7 s: DSNU and dark-current patterns removed (slopes on both ≈ 0, against ≈ 1 raw). */
    uint16_t *dk = frames[nd + nf + 2];
    sm_frame(&sn, phi_dark, 0.7, &seed, dk);
    EXPECT_OK(fc_calibration_apply(&cal, dk, W, 0.7, out, W));
    static float dark_dn[N];
    for (size_t j = 0; j < N; ++j) {
        res[j] = cal.defect[j] ? 0.0f : out[j] * (float)(2.0 * 0.7); /* back to DN */
        raw_only[j] = (float)(dk[j] - 256.0);
        dark_dn[j] = (float)(2.0 * 0.7 * dark_e[j]);
    }
    EXPECT(fabs(pattern_slope(res, black, cal.defect)) < 0.05);
    EXPECT(fabs(pattern_slope(res, dark_dn, cal.defect)) < 0.05);
    EXPECT(pattern_slope(raw_only, black, cal.defect) > 0.8);

    /* Bad input: one exposure time cannot separate black from dark current; a frame without data. */
    EXPECT_EQ(fc_calibration_fit_dark(&cal, darks, 8, 8.0, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "two distinct exposure") != NULL);
    darks[3].data = NULL;
    EXPECT_EQ(fc_calibration_fit_dark(&cal, darks, nd, 8.0, err, sizeof err), FC_ERR_NULL_ARGUMENT);
    EXPECT(strstr(err, "frame 3") != NULL);
    fc_calibration_free(&cal);
    TEST_DONE();
}
