/* The automatic bracket: a plan exposes every irradiance of its range well; over a scan whose brightness jumps
 * by up to 10× between positions, prediction from the last merge plus extension leaves no pixel saturated or
 * underexposed (frames from the tests' sensor model, tests/common/sensor_model.h).
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "filtercam/hdr.h"
#include "sensor_model.h"

#define W 64
#define H 64
#define N (W * H)

static void setup(fc_calibration *cal)
{
    EXPECT_OK(fc_calibration_init(cal, W, H, 256.0));
    cal->gain = 2.0;
    cal->read_noise = 3.0;
    cal->saturation = 60000.0;
}

/* Does some frame put the signal g·Φ·t into [low, high]·(saturation − black)? */
static int well_exposed(const fc_calibration *cal, const fc_bracket_config *cfg, const double *t, uint32_t n,
                        double phi)
{
    const double range = cal->saturation - 256.0;
    for (uint32_t i = 0; i < n; ++i) {
        const double s = cal->gain * phi * t[i];
        if (s >= cfg->low * range * (1 - 1e-9) && s <= cfg->high * range * (1 + 1e-9)) {
            return 1;
        }
    }
    return 0;
}

static void test_plan(const fc_calibration *cal)
{
    fc_bracket_config cfg;
    fc_bracket_config_default(&cfg);
    double t[FC_HDR_MAX_FRAMES];
    uint32_t n = 0;
    int covered = 0;
    EXPECT_OK(fc_bracket_plan(cal, &cfg, 1e3, 1e8, t, &n, &covered));
    EXPECT(covered);
    EXPECT_EQ(n, 4); /* ratio 2500 in steps of 40 */
    for (uint32_t i = 1; i < n; ++i) {
        EXPECT(t[i] > t[i - 1]);
    }
    int all = 1;
    for (int k = 0; k <= 500; ++k) {
        all &= well_exposed(cal, &cfg, t, n, pow(10.0, 3.0 + 5.0 * k / 500.0));
    }
    EXPECT(all);
    /* A narrow range needs one frame; the camera's limits and max_frames are reported as not covered. */
    EXPECT_OK(fc_bracket_plan(cal, &cfg, 1e5, 2e5, t, &n, &covered));
    EXPECT(n == 1 && covered);
    cfg.exposure_max_s = 0.1;
    EXPECT_OK(fc_bracket_plan(cal, &cfg, 1e3, 1e8, t, &n, &covered));
    EXPECT(!covered && t[n - 1] <= 0.1);
    fc_bracket_config_default(&cfg);
    cfg.max_frames = 2;
    EXPECT_OK(fc_bracket_plan(cal, &cfg, 1e3, 1e8, t, &n, &covered));
    EXPECT(!covered && n == 2);
    cfg.low = 0.9;
    EXPECT_EQ(fc_bracket_plan(cal, &cfg, 1e3, 1e8, t, &n, &covered), FC_ERR_INVALID_ARGUMENT);
}

static void test_scan(const fc_calibration *cal)
{
    static float base[N], phi[N], irr[N];
    static uint16_t raw[FC_HDR_MAX_FRAMES][N];
    uint64_t seed = 7;
    for (size_t j = 0; j < N; ++j) {
        base[j] = (float)pow(10.0, 3.0 + 2.5 * ((double)(j % W) / W));
    }
    /* Position-to-position brightness: steps within the prediction margin, and two jumps by 10. */
    const double factor[10] = {1, 1.5, 2, 2.5, 25, 20, 15, 1.5, 1.2, 1};
    sm_sensor sn = {.width = W, .height = H, .gain = 2.0, .read_noise = 3.0, .full_well = 30000, .black = cal->black};
    fc_bracket_config cfg;
    fc_bracket_config_default(&cfg);
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    opt.well_exposed_low = cfg.low;
    double lo = 1e2, hi = 1e6; /* the first position: a guess */
    uint32_t extra = 0, total = 0;
    for (int m = 0; m < 10; ++m) {
        for (size_t j = 0; j < N; ++j) {
            phi[j] = (float)(base[j] * factor[m]);
        }
        double t[FC_HDR_MAX_FRAMES];
        uint32_t n = 0;
        int covered = 0;
        EXPECT_OK(fc_bracket_plan(cal, &cfg, lo, hi, t, &n, &covered));
        const uint32_t planned = n;
        fc_hdr_frame f[FC_HDR_MAX_FRAMES];
        fc_hdr_stats st;
        for (uint32_t i = 0; i < n; ++i) {
            sm_frame(&sn, phi, t[i], &seed, raw[i]);
            f[i] = (fc_hdr_frame){.data = raw[i], .stride = W, .exposure_s = t[i]};
        }
        for (;;) {
            EXPECT_OK(fc_hdr_merge(cal, f, n, &opt, irr, NULL, W, &st, NULL, 0));
            double add_t = 0;
            int add = 0;
            EXPECT_OK(fc_bracket_extend(&cfg, t, n, &st, &add_t, &add));
            if (!add) {
                break;
            }
            t[n] = add_t;
            sm_frame(&sn, phi, add_t, &seed, raw[n]);
            f[n] = (fc_hdr_frame){.data = raw[n], .stride = W, .exposure_s = add_t};
            n++;
            extra++;
        }
        total += n;
        const double step = m ? fmax(factor[m] / factor[m - 1], factor[m - 1] / factor[m]) : 1;
        if (step < cfg.margin) {
            EXPECT_EQ(n, planned); /* the prediction alone sufficed */
        }
        EXPECT_EQ(st.saturated, 0);
        EXPECT_EQ(st.underexposed, 0);
        EXPECT_OK(fc_bracket_predict(&cfg, irr, W, H, W, 0.0, &lo, &hi));
    }
    fprintf(stderr, "scan of 10 positions: %u frames, %u of them added after the merge\n", total, extra);
    EXPECT(extra >= 1 && extra <= 4); /* only the two jumps beyond the margin need frames added */
}

int main(void)
{
    fc_calibration cal;
    setup(&cal);
    test_plan(&cal);
    test_scan(&cal);
    fc_calibration_free(&cal);
    TEST_DONE();
}
