/* The simulated camera: URI options, frames through the forward model and the sensor model (bit-identical per
 * seed), and triggered capture following the in-process simulated controller (pulse width = exposure, head
 * position of the rising edge, controller time, drops when every buffer is held).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "camera_check.h"
#include "fcproto/fcproto.h"
#include "fcsim/sim.h"
#include "filtercam/camera_sim.h"
#include "filtercam/gantry.h"
#include "filtercam/transport.h"
#include "filtercam/transport_sim.h"
#include "sim_rig.h"

enum { W = 48, H = 32 };
#define SMALL "width=48&height=32&pitch_um=20&order=3"

static fc_camera *open_uri(const char *uri)
{
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX] = "";
    if (fc_camera_open(uri, &cam, err, sizeof err) != FC_OK) {
        fprintf(stderr, "open %s: %s\n", uri, err);
        g_failures++;
    }
    return cam;
}

static void start(fc_camera *cam, fc_trigger_mode mode, uint32_t buffers, double exposure_us)
{
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.trigger = mode;
    cfg.buffers = buffers;
    cfg.exposure_us = exposure_us;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
}

/* The forward model's image at head position (x, y) for the URI's geometry and the default scene. */
static void forward_at(double x, double y, double *out)
{
    const fc_scan_geometry g = {.h = 10,
                                .d = 30,
                                .x0 = x,
                                .y0 = y,
                                .nx = 1,
                                .ny = 1,
                                .pitch_x = 0.02,
                                .pitch_y = 0.02,
                                .width = W,
                                .height = H};
    fc_forward_options opt;
    fc_forward_options_default(&opt);
    opt.order = 3;
    sim_rig_default_scene(&g, &opt, out, (size_t)W * H);
}

static void test_uri_and_free_run(void)
{
    fc_camera *cam = open_uri("sim:?" SMALL "&seed=5&x_mm=3&y_mm=-2");
    if (!cam) {
        return;
    }
    fc_camera_format f[4];
    size_t n = 0;
    EXPECT_OK(fc_camera_formats(cam, f, 4, &n));
    EXPECT_EQ(n, 1);
    EXPECT(strcmp(f[0].name, "Y12") == 0);
    EXPECT_EQ(f[0].width_max, W);
    start(cam, FC_TRIGGER_FREE_RUN, 2, 20000);
    fc_camera_frame fr;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
    EXPECT_EQ(fr.width, W);
    EXPECT_EQ(fr.sample, FC_SAMPLE_U16);
    EXPECT_EQ(fr.info.bits, 12);
    EXPECT_NEAR(fr.info.exposure_us, 20000, 0);
    EXPECT_NEAR(fr.info.black_level, 60, 0);
    EXPECT_NEAR(fr.info.head_mm[0], 3, 0);
    EXPECT_NEAR(fr.info.head_mm[1], -2, 0);
    /* The noise-free irradiance is the forward model's at the head position, bit for bit. */
    double want[W * H];
    forward_at(3, -2, want);
    const double *irr = fc_camera_sim_last_irradiance(cam);
    EXPECT(irr && memcmp(irr, want, sizeof want) == 0);
    /* … and the raw frame is the sensor model applied to it (frame index = sequence). */
    uint16_t raw[W * H];
    EXPECT_OK(fc_sensor_expose(fc_camera_sim_sensor(cam), want, W * H, 20000, 1.0, fr.info.sequence, raw, W * H));
    EXPECT(memcmp(raw, fr.data, sizeof raw) == 0);
    double signal = 0;
    for (size_t i = 0; i < W * H; i++) {
        signal += ((const uint16_t *)fr.data)[i] - 60.0;
    }
    EXPECT(signal / (W * H) > 10); /* the LED is visible through the aperture */
    EXPECT_OK(fc_camera_release(cam, &fr));
    fc_camera_close(cam);
}

static void frames_of(const char *uri, uint16_t *out, int count)
{
    fc_camera *cam = open_uri(uri);
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_FREE_RUN, 2, 5000);
    for (int k = 0; k < count; k++) {
        fc_camera_frame fr;
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
        memcpy(out + (size_t)k * W * H, fr.data, (size_t)W * H * sizeof *out);
        EXPECT_OK(fc_camera_release(cam, &fr));
    }
    fc_camera_close(cam);
}

static void test_bit_identical(void)
{
    static uint16_t a[2 * W * H], b[2 * W * H], c[2 * W * H];
    frames_of("sim:?" SMALL "&seed=11", a, 2);
    frames_of("sim:?" SMALL "&seed=11&threads=3", b, 2);
    frames_of("sim:?" SMALL "&seed=12", c, 2);
    EXPECT(memcmp(a, b, sizeof a) == 0);
    EXPECT(memcmp(a, a + W * H, W * H * sizeof *a) != 0); /* consecutive frames: fresh noise */
    EXPECT(memcmp(a, c, sizeof a) != 0);
}

static void test_irradiance_output_and_bad_options(void)
{
    fc_camera *cam = open_uri("sim:?" SMALL "&output=irradiance");
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_FREE_RUN, 1, 1000);
    fc_camera_frame fr;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
    EXPECT_EQ(fr.sample, FC_SAMPLE_F32);
    double want[W * H];
    forward_at(0, 0, want);
    int same = 1;
    for (size_t i = 0; i < W * H; i++) {
        same &= ((const float *)fr.data)[i] == (float)want[i];
    }
    EXPECT(same);
    EXPECT_OK(fc_camera_release(cam, &fr));
    fc_camera_close(cam);

    char err[FC_CAMERA_ERR_MAX];
    EXPECT_RESULT(fc_camera_open("sim:?colour=blue", &cam, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "colour") != NULL);
    EXPECT_RESULT(fc_camera_open("sim:?qe=2", &cam, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "quantum_efficiency") != NULL);
    EXPECT_RESULT(fc_camera_open("sim:?width=ten", &cam, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "width=ten") != NULL);
    cam = open_uri("sim:?" SMALL);
    if (!cam) {
        return;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.trigger = FC_TRIGGER_PULSE_WIDTH;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT(strstr(fc_camera_last_error(cam), "simulated controller") != NULL);
    cfg.trigger = FC_TRIGGER_FREE_RUN;
    cfg.exposure_us = 1e9;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(fc_camera_last_error(cam), "outside the camera's range") != NULL);
    cfg.exposure_us = 1000;
    cfg.width = 640;
    cfg.height = 480;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    fc_camera_close(cam);
}

/* A caller's render hook: a uniform 0.01 W/m² scene; the noise index it returns makes frames reproducible. */
static fc_result uniform_scene(void *user, double x_mm, double y_mm, double exposure_us, double *irradiance, size_t n,
                               uint64_t *noise_index)
{
    int *calls = user;
    (*calls)++;
    EXPECT_NEAR(x_mm, 3, 0);
    EXPECT_NEAR(y_mm, -2, 0);
    EXPECT_NEAR(exposure_us, 5000, 0);
    for (size_t i = 0; i < n; i++) {
        irradiance[i] = 0.01;
    }
    *noise_index = 7;
    return FC_OK;
}

static void test_render_hook(void)
{
    fc_camera *cam = open_uri("sim:?" SMALL "&seed=4&x_mm=3&y_mm=-2");
    if (!cam) {
        return;
    }
    int calls = 0;
    EXPECT_OK(fc_camera_sim_set_render(cam, uniform_scene, &calls));
    start(cam, FC_TRIGGER_FREE_RUN, 2, 5000);
    EXPECT_RESULT(fc_camera_sim_set_render(cam, NULL, NULL), FC_ERR_STATE); /* not while streaming */
    static uint16_t first[W * H];
    for (int k = 0; k < 2; k++) {
        fc_camera_frame fr;
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
        EXPECT_EQ(fr.info.sequence, (uint64_t)k);
        const double *irr = fc_camera_sim_last_irradiance(cam);
        EXPECT(irr && irr[0] == 0.01 && irr[W * H - 1] == 0.01);
        uint16_t raw[W * H];
        EXPECT_OK(fc_sensor_expose(fc_camera_sim_sensor(cam), irr, W * H, 5000, 1.0, 7, raw, W * H));
        EXPECT(memcmp(raw, fr.data, sizeof raw) == 0); /* noise index 7, not the sequence */
        if (k == 0) {
            memcpy(first, fr.data, sizeof first);
        } else {
            EXPECT(memcmp(first, fr.data, sizeof first) == 0);
        }
        EXPECT_OK(fc_camera_release(cam, &fr));
    }
    EXPECT_EQ(calls, 2);
    fc_camera_close(cam);
}

/* ---------------------------------------------------------------- with the simulated controller */

static fc_gantry *open_gantry(struct fcsim **sim_out)
{
    struct fcsim_config sc;
    fcsim_config_default(&sc, 0);
    /* The head starts 10 mm from its home switches, not 100: homing is only this test's setup, and the simulator
     * computes every main-loop pass of it (the fast clock skips only idle time). From 100 mm it is more than 15 s
     * of virtual motion (three axes in turn, 100 mm each at 20 mm/s), which under ASan on a loaded machine took
     * longer than the 20 s wall-clock wait of sim_rig_configure_and_home. */
    for (unsigned a = 0; a < sc.axes; a++) {
        sc.axis[a].start_mm = 10.0;
    }
    return sim_rig_open(&sc, sim_out);
}

static void home_and_move(fc_gantry *g, double x, double y)
{
    sim_rig_configure_and_home(g, 3);
    fcp_move_msg_t m = {.move_id = 1, .axis_mask = 3, .target_um = {(int32_t)(x * 1000), (int32_t)(y * 1000), 0, 0}};
    EXPECT_EQ(fc_gantry_move(g, &m, NULL), 0);
    EXPECT_EQ(fc_gantry_wait_move(g, 1, 20000, NULL), 0);
}

/* Let the controller run (a status query drives the in-process transport) until pulse `index` has ended. */
static void wait_pulse_ended(fc_gantry *g, struct fcsim *sim, uint64_t index)
{
    struct fcsim_trigger_pulse p = {0};
    for (int i = 0; i < 10000 && !(fcsim_trigger_log(sim, index, &p, 1) == 1 && p.end_us != 0); i++) {
        EXPECT_EQ(fc_gantry_get_status(g, NULL), 0);
    }
    EXPECT(p.end_us != 0);
}

/* A simulated controller with the head at (x, y) mm, and the camera `uri` following it; NULL on failure. */
static fc_camera *open_following(const char *uri, double x, double y, struct fcsim **sim, fc_gantry **g)
{
    *g = open_gantry(sim);
    if (!*g) {
        return NULL;
    }
    home_and_move(*g, x, y);
    fc_camera *cam = open_uri(uri);
    if (cam) {
        EXPECT_OK(fc_camera_attach_controller(cam, *g));
    }
    return cam;
}

static void test_triggered_by_controller(void)
{
    struct fcsim *sim = NULL;
    fc_gantry *g = NULL;
    fc_camera *cam = open_following("sim:?" SMALL "&seed=3", 12.5, 7.0, &sim, &g);
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_PULSE_WIDTH, 4, 10000);
    const uint64_t first = fcsim_trigger_count(sim);
    /* A bracket timed by the controller: 3 pulses of 2 ms, 20 ms apart; each pulse width is that frame's exposure. */
    EXPECT_EQ(fc_gantry_trigger(g, 2000, 3, 20000, NULL), 0);
    for (int k = 0; k < 3; k++) {
        fc_camera_frame fr;
        EXPECT_OK(fc_camera_dequeue(cam, 10000, &fr));
        struct fcsim_trigger_pulse p;
        EXPECT_EQ(fcsim_trigger_log(sim, first + (uint64_t)k, &p, 1), 1);
        EXPECT_EQ(fr.info.trigger_index, (int64_t)(first + (uint64_t)k));
        EXPECT_NEAR(fr.info.exposure_us, (double)(p.end_us - p.start_us), 0);
        EXPECT_NEAR(fr.info.exposure_us, 2000, 50);
        EXPECT_EQ(fr.info.controller_time_valid, 1);
        EXPECT_EQ(fr.info.controller_us, p.device_start_us);
        EXPECT_NEAR(fr.info.head_mm[0], p.start_mm[0], 0);
        EXPECT_NEAR(fr.info.head_mm[0], 12.5, 1.0 / 80); /* where the head was moved to, within a step */
        EXPECT_NEAR(fr.info.head_mm[1], 7.0, 1.0 / 80);
        EXPECT_EQ(fr.info.sequence, (uint64_t)k);
        EXPECT_EQ(fr.info.dropped_before, 0);
        EXPECT(fr.info.timestamp_ns > 0);
        if (k == 0) {
            double at[W * H];
            forward_at(p.start_mm[0], p.start_mm[1], at);
            EXPECT(memcmp(fc_camera_sim_last_irradiance(cam), at, sizeof at) == 0);
        }
        EXPECT_OK(fc_camera_release(cam, &fr));
    }

    /* The caller holds both buffers of a 2-deep queue: of 4 pulses, 2 become frames, 2 are dropped, reported. */
    EXPECT_OK(fc_camera_stop(cam));
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.trigger = FC_TRIGGER_EXTERNAL;
    cfg.buffers = 2;
    cfg.exposure_us = 777;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    const uint64_t base = fcsim_trigger_count(sim);
    EXPECT_EQ(fc_gantry_trigger(g, 500, 2, 5000, NULL), 0);
    fc_camera_frame a, b, c;
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &a));
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &b));
    EXPECT_NEAR(a.info.exposure_us, 777, 0); /* EXTERNAL: the set exposure, started by the edge */
    EXPECT_EQ(fc_gantry_trigger(g, 500, 2, 5000, NULL), 0);
    wait_pulse_ended(g, sim, base + 3);
    fc_camera_frame none;
    EXPECT_RESULT(fc_camera_dequeue(cam, 200, &none), FC_ERR_STATE); /* all held */
    EXPECT_OK(fc_camera_release(cam, &a));
    EXPECT_OK(fc_camera_release(cam, &b));
    EXPECT_EQ(fc_gantry_trigger(g, 500, 1, 0, NULL), 0);
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &c));
    EXPECT_EQ(c.info.trigger_index, (int64_t)(base + 4));
    EXPECT_EQ(c.info.dropped_before, 2);
    EXPECT_EQ(c.info.sequence, 2);
    EXPECT_OK(fc_camera_release(cam, &c));
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.dropped, 2);
    EXPECT_EQ(st.delivered, 3);
    /* No pulse: a timeout that says what to do. */
    EXPECT_RESULT(fc_camera_dequeue(cam, 50, &c), FC_ERR_TIMEOUT);
    EXPECT(strstr(fc_camera_last_error(cam), "fire the controller's trigger") != NULL);
    fc_camera_close(cam);
    fc_gantry_close(g);
    fcsim_destroy(sim);
}

/* Frames are rendered when the pulse ends, not when dequeued: a consumer slower than late_us gets late frames; with
 * a queue one deep, a second fast pulse finds it full and is dropped — both reported. */
static void test_late_and_dropped(void)
{
    struct fcsim *sim = NULL;
    fc_gantry *g = NULL;
    fc_camera *cam = open_following("sim:?" SMALL "&seed=8", 5.0, 5.0, &sim, &g);
    if (!cam) {
        return;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.trigger = FC_TRIGGER_EXTERNAL;
    cfg.buffers = 1;
    cfg.exposure_us = 500;
    cfg.late_us = 5000;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    const uint64_t base = fcsim_trigger_count(sim);
    EXPECT_EQ(fc_gantry_trigger(g, 500, 2, 2000, NULL), 0); /* two pulses 2 ms apart */
    wait_pulse_ended(g, sim, base + 1);
    /* The slow consumer of this scenario: it comes 30 ms after the exposures, 6 times late_us. */
    const struct timespec slow = {0, 30000000};
    nanosleep(&slow, NULL);
    fc_camera_frame a, b;
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &a));
    EXPECT_EQ(a.info.trigger_index, (int64_t)base);
    EXPECT_EQ(a.info.dropped_before, 0);
    EXPECT_EQ(a.info.late, 1);
    EXPECT_OK(fc_camera_release(cam, &a));
    EXPECT_EQ(fc_gantry_trigger(g, 500, 1, 0, NULL), 0);
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &b));
    EXPECT_EQ(b.info.trigger_index, (int64_t)(base + 2));
    EXPECT_EQ(b.info.dropped_before, 1); /* the second pulse: the one buffer held frame a */
    EXPECT_EQ(b.info.sequence, 1);
    EXPECT_OK(fc_camera_release(cam, &b));
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.delivered, 2);
    EXPECT_EQ(st.dropped, 1);
    EXPECT(st.late >= 1);
    /* Taken well within late_us: not late. */
    EXPECT_OK(fc_camera_stop(cam));
    cfg.late_us = 10000000;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    EXPECT_EQ(fc_gantry_trigger(g, 500, 1, 0, NULL), 0);
    EXPECT_OK(fc_camera_dequeue(cam, 10000, &a));
    EXPECT_EQ(a.info.late, 0);
    EXPECT_EQ(a.info.dropped_before, 0);
    EXPECT_OK(fc_camera_release(cam, &a));
    EXPECT_RESULT(fc_camera_attach_controller(cam, NULL), FC_ERR_STATE); /* the render thread follows it */
    fc_camera_close(cam);
    fc_gantry_close(g);
    fcsim_destroy(sim);
}

/* Head (0, −10) mm, 0.2 mm pixels: pixels in the shadow of the aperture's edge come out of the forward model a few
 * ulps below zero; the camera exposes them as no light (the sensor model refuses negative irradiance). */
static void test_shadow_edge_round_off(void)
{
    enum { EW = 64, EH = 48 };
    const fc_scan_geometry g = {.h = 10,
                                .d = 30,
                                .x0 = 0,
                                .y0 = -10,
                                .nx = 1,
                                .ny = 1,
                                .pitch_x = 0.2,
                                .pitch_y = 0.2,
                                .width = EW,
                                .height = EH};
    fc_forward_options opt;
    fc_forward_options_default(&opt);
    opt.order = 4;
    static double e[EW * EH];
    sim_rig_default_scene(&g, &opt, e, EW * EH);
    double lo = 0, peak = 0;
    for (size_t i = 0; i < EW * EH; i++) {
        lo = e[i] < lo ? e[i] : lo;
        peak = e[i] > peak ? e[i] : peak;
    }
    EXPECT(lo < 0 && lo > -1e-12 * peak); /* the case exists, and it is round-off */
    fc_camera *cam = open_uri("sim:?width=64&height=48&pitch_um=200&x_mm=0&y_mm=-10");
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_FREE_RUN, 1, 100);
    fc_camera_frame fr;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
    EXPECT_OK(fc_camera_release(cam, &fr));
    fc_camera_close(cam);
}

/* The injected unplug: two more frames, then every dequeue and a restart fail with FC_ERR_DISCONNECTED saying the
 * camera is gone, as the V4L2 backend on ENODEV; a camera opened again works. */
static void test_unplug(void)
{
    fc_camera *cam = open_uri("sim:?" SMALL);
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_FREE_RUN, 2, 1000);
    EXPECT_OK(fc_camera_sim_unplug_after(cam, 2));
    fc_camera_frame fr;
    for (int k = 0; k < 2; k++) {
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
        EXPECT_OK(fc_camera_release(cam, &fr));
    }
    EXPECT_RESULT(fc_camera_dequeue(cam, 1000, &fr), FC_ERR_DISCONNECTED);
    EXPECT(strstr(fc_camera_last_error(cam), "the camera is gone") != NULL);
    EXPECT_OK(fc_camera_stop(cam));
    EXPECT_RESULT(fc_camera_start(cam), FC_ERR_DISCONNECTED);
    EXPECT_RESULT(fc_camera_sim_unplug_after(NULL, 0), FC_ERR_INVALID_ARGUMENT);
    fc_camera_close(cam);
    cam = open_uri("sim:?" SMALL);
    if (!cam) {
        return;
    }
    start(cam, FC_TRIGGER_FREE_RUN, 2, 1000);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &fr));
    EXPECT_OK(fc_camera_release(cam, &fr));
    fc_camera_close(cam);
}

int main(void)
{
    test_uri_and_free_run();
    test_bit_identical();
    test_irradiance_output_and_bad_options();
    test_render_hook();
    test_triggered_by_controller();
    test_late_and_dropped();
    test_shadow_edge_round_off();
    test_unplug();
    TEST_DONE();
}
