/* Debevec–Malik recovery of a gamma-2.2 camera's response from a bracket of 8-bit codes, and a merge through the
 * recovered table that gives irradiance ratios right.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "filtercam/hdr.h"
#include "sensor_model.h"

#define P      300
#define FR     8
#define LEVELS 256

/* The camera: code = round(255·(X/X_s)^(1/2.2) + 0.3·noise), X = Φ·t, clipped to [0, 255]. */
static uint16_t code_of(double x, uint64_t *seed)
{
    const double c = floor(255.0 * pow(x / 1000.0, 1.0 / 2.2) + 0.3 * sm_gauss(seed) + 0.5);
    return (uint16_t)(c < 0 ? 0 : c > 255 ? 255 : c);
}

int main(void)
{
    uint64_t seed = 31;
    static uint16_t codes[FR][P];
    const uint16_t *rows[FR];
    double t[FR], phi[P];
    for (int k = 0; k < P; ++k) {
        phi[k] = pow(10.0, 1.0 + 2.0 * sm_unit(&seed));
    }
    for (int i = 0; i < FR; ++i) {
        t[i] = 0.05 * pow(2.0, i);
        for (int k = 0; k < P; ++k) {
            codes[i][k] = code_of(phi[k] * t[i], &seed);
        }
        rows[i] = codes[i];
    }
    double curve[LEVELS];
    char err[200] = "";
    EXPECT_OK(fc_hdr_response_recover(rows, t, FR, P, LEVELS, 10.0, curve, err, sizeof err));
    double worst = 0;
    for (int z = 30; z <= 230; ++z) {
        const double got = exp(curve[z] - curve[128]), want = pow(z / 128.0, 2.2);
        worst = fmax(worst, fabs(got / want - 1));
    }
    fprintf(stderr, "recovered response: worst relative error %.4f over codes 30..230\n", worst);
    EXPECT(worst < 0.03);

    /* Merge through the table: two regions of irradiance 20 and 200 (ratio 10) over 8 frames. */
    float table[LEVELS];
    EXPECT_OK(fc_hdr_response_table(curve, LEVELS, 0, 255, table));
    fc_calibration cal;
    EXPECT_OK(fc_calibration_init(&cal, 64, 2, 0.0));
    cal.saturation = 255;
    cal.read_noise = 0.5;
    static uint16_t img[FR][128];
    fc_hdr_frame f[FR];
    for (int i = 0; i < FR; ++i) {
        for (int j = 0; j < 128; ++j) {
            img[i][j] = code_of((j < 64 ? 20.0 : 200.0) * t[i], &seed);
        }
        f[i] = (fc_hdr_frame){.data = img[i], .stride = 64, .exposure_s = t[i]};
    }
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    opt.response = table;
    opt.response_size = LEVELS;
    float irr[128];
    EXPECT_OK(fc_hdr_merge(&cal, f, FR, &opt, irr, NULL, 64, NULL, err, sizeof err));
    double a = 0, b = 0;
    for (int j = 0; j < 64; ++j) {
        a += irr[j] / 64.0;
        b += irr[64 + j] / 64.0;
    }
    fprintf(stderr, "merged through the table: ratio %.4f (truth 10)\n", b / a);
    EXPECT_NEAR(b / a, 10.0, 0.3);

    EXPECT_EQ(fc_hdr_response_recover(rows, t, 1, P, LEVELS, 10.0, curve, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    codes[0][0] = 300;
    EXPECT_EQ(fc_hdr_response_recover(rows, t, FR, P, LEVELS, 10.0, curve, err, sizeof err), FC_ERR_FORMAT);
    fc_calibration_free(&cal);
    TEST_DONE();
}
