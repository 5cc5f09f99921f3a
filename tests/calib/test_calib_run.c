/* The calibration sequence through the camera API with the simulated camera: the light callback switches the
 * scene's LED off for the darks and on for the flats; the fitted calibration is checked against the simulated
 * sensor's truth (gain, read noise, defects, response × illumination), the light is off afterwards, and a bad plan
 * or a failing light switch is a clear error.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/calib_run.h"
#include "filtercam/camera_sim.h"

#define W 96
#define H 64

typedef struct lamp {
    fc_source *src;
    double l0; /* the LED's radiance when on */
    int on, switches, broken;
} lamp;

static fc_result lamp_switch(void *user, int on)
{
    lamp *l = user;
    if (l->broken && on) {
        return FC_ERR_DEVICE;
    }
    l->src->u.led.l0 = on ? l->l0 : 0.0;
    l->on = on;
    l->switches++;
    return FC_OK;
}

/* Counts the frames; stops the sequence at frame `stop_at` (0: never), as Ctrl-C would. */
typedef struct counter {
    uint32_t frames, total, stop_at;
} counter;

static fc_result count_frames(void *user, uint32_t done, uint32_t total)
{
    counter *c = user;
    c->frames = done;
    c->total = total;
    return c->stop_at && done >= c->stop_at ? FC_ERR_INTERRUPTED : FC_OK;
}

static double mean_of(const double *v, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; ++i) {
        s += v[i];
    }
    return s / (double)n;
}

int main(void)
{
    const fc_pose pose = {.centre = {0, 0, 200}, .normal = {0, 0, -1}, .rotation = 0};
    fc_source src;
    EXPECT_OK(fc_source_led(&src, &pose, 1.0, 2.0, 1e-3));
    lamp lp = {.src = &src, .l0 = src.u.led.l0, .on = 1};
    fc_sim_camera_config cfg;
    EXPECT_OK(fc_sim_camera_config_default(&cfg));
    cfg.sensor.width = W;
    cfg.sensor.height = H;
    cfg.sensor.seed = 11;
    cfg.sensor.hot_fraction = 1e-3;
    cfg.sensor.dead_fraction = 1e-3;
    cfg.scene.source = &src;
    fc_camera *cam = NULL;
    char err[512] = "";
    EXPECT_OK(fc_camera_open_sim(NULL, &cfg, &cam, err, sizeof err));
    if (!cam) {
        fprintf(stderr, "open: %s\n", err);
        return 1;
    }
    fc_camera_config cc;
    fc_camera_config_init(&cc);
    cc.exposure_us = 1000;
    EXPECT_OK(fc_camera_configure(cam, &cc, NULL));

    /* A probe frame gives the LED's irradiance, hence exposures of 1000 .. 8000 electrons (full well 10000). */
    fc_camera_frame fr;
    EXPECT_OK(fc_camera_start(cam));
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &fr));
    EXPECT_OK(fc_camera_release(cam, &fr));
    EXPECT_OK(fc_camera_stop(cam));
    const fc_sensor *sensor = fc_camera_sim_sensor(cam);
    const fc_sensor_model *m = fc_sensor_get_model(sensor);
    const double epw = m->quantum_efficiency * m->pitch_x_mm * m->pitch_y_mm * 1e-6 * m->wavelength_nm * 1e-9 /
                       (6.62607015e-34 * 299792458.0);
    const double rate = mean_of(fc_camera_sim_last_irradiance(cam), W * H) * epw; /* e-/s */
    const double flat_t[4] = {1000 / rate, 3000 / rate, 5000 / rate, 8000 / rate};
    const double dark_t[3] = {1e-3, 0.5, 1.0};
    fc_calib_plan plan = {.dark_exposures_s = dark_t,
                          .dark_count = 3,
                          .dark_frames = 8,
                          .flat_exposures_s = flat_t,
                          .flat_count = 4,
                          .flat_frames = 4,
                          .overexposed_s = 30000 / rate,
                          .gain = 1.0,
                          .hot_sigmas = 8,
                          .dead_tolerance = 0.5,
                          .saturation_margin_dn = 4.0,
                          .timeout_ms = 10000};
    counter cnt = {0};
    plan.progress = count_frames;
    plan.progress_user = &cnt;
    fc_calibration cal;
    fc_linearity lin;
    EXPECT_OK(fc_calibrate_camera(cam, &plan, lamp_switch, &lp, &cal, &lin, err, sizeof err));
    if (!cal.black) {
        fprintf(stderr, "calibrate: %s\n", err);
        return 1;
    }
    EXPECT(!lp.on && lp.switches == 3); /* off, on, off */
    EXPECT(cnt.frames == 3 * 8 + 4 * 4 + 1 && cnt.total == cnt.frames);
    const double read_truth = sqrt(pow(m->conversion_dn_per_e * m->read_noise_e, 2) + 1.0 / 12.0);
    fprintf(stderr,
            "sim camera: gain %.4f (truth %.4f), read noise %.3f (truth %.3f), saturation %.0f, "
            "linearity %.2g, id %s\n",
            cal.gain, m->conversion_dn_per_e, cal.read_noise, read_truth, cal.saturation, lin.max_rel_deviation,
            cal.id);
    EXPECT_NEAR(cal.gain, m->conversion_dn_per_e, 0.05 * m->conversion_dn_per_e); /* 6144 pixels per level */
    EXPECT_NEAR(cal.read_noise, read_truth, 0.05 * read_truth);
    EXPECT(lin.max_rel_deviation < 0.01);
    EXPECT(strncmp(cal.id, "cal-", 4) == 0);
    /* Defects and the flat: the sensor's truth times the (noise-free) illumination of the last frame. */
    const uint8_t *def = fc_sensor_defect_map(sensor);
    const double *resp = fc_sensor_response_map(sensor), *e = fc_camera_sim_last_irradiance(cam);
    double norm = 0;
    size_t good = 0, missed = 0, false_def = 0;
    for (size_t j = 0; j < W * H; ++j) {
        if (def[j] && !cal.defect[j]) {
            missed++;
        }
        if (!def[j] && cal.defect[j]) {
            false_def++;
        }
        if (def[j] || cal.defect[j]) {
            continue;
        }
        norm += resp[j] * e[j];
        good++;
    }
    norm /= (double)good;
    double d2 = 0;
    for (size_t j = 0; j < W * H; ++j) {
        if (def[j] || cal.defect[j]) {
            continue;
        }
        const double d = cal.flat[j] - resp[j] * e[j] / norm;
        d2 += d * d;
    }
    const double flat_noise = 1.0 / sqrt(4 * 8000.0);
    fprintf(stderr, "flat rms error %.2g (shot noise %.2g); defects missed %zu, false %zu\n", sqrt(d2 / (double)good),
            flat_noise, missed, false_def);
    EXPECT(sqrt(d2 / (double)good) < 1.2 * flat_noise);
    EXPECT_EQ(missed, 0);
    EXPECT(false_def <= 1);
    fc_calibration_free(&cal);

    /* Interrupted (the progress callback says so) among the flats: that result, nothing returned, the light off. */
    cnt.stop_at = 30;
    EXPECT_EQ(fc_calibrate_camera(cam, &plan, lamp_switch, &lp, &cal, NULL, err, sizeof err), FC_ERR_INTERRUPTED);
    EXPECT(strstr(err, "30 of 41") != NULL);
    EXPECT(cal.black == NULL && !lp.on);
    cnt.stop_at = 0;

    /* A light that will not switch on: an error naming it, nothing returned, the light off. */
    lp.broken = 1;
    EXPECT_EQ(fc_calibrate_camera(cam, &plan, lamp_switch, &lp, &cal, NULL, err, sizeof err), FC_ERR_DEVICE);
    EXPECT(strstr(err, "light on") != NULL);
    EXPECT(cal.black == NULL && !lp.on);
    plan.dark_count = 1;
    EXPECT_EQ(fc_calibrate_camera(cam, &plan, lamp_switch, &lp, &cal, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "dark exposures") != NULL);
    fc_camera_close(cam);
    TEST_DONE();
}
