/* The sequencer core against the in-process simulated controller and the simulated camera (32 × 24 px): every
 * position measured once, through triggered brackets, matched frames, the calibration and the HDR merge — the merged
 * irradiance agrees with the forward model's truth within the merge's own variance; injected dropped frames are
 * caught and the bracket fired again; the film passes change with the queue drained; abort leaves a written prefix
 * and a second run over the rest completes the scan; pause holds; bad setups fail with a message naming the cause.
 * `test_sequencer gpio` (under sim/umockdev/run_gpio.py): the host GPIO trigger, the simulated camera following the
 * fake chip's line that CAM_TRIGGER drives.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "camera/fake_v4l2.h"
#include "check.h"
#include "fcproto/fcproto.h"
#include "fcsim/sim.h"
#include "filtercam/camera_sim.h"
#include "filtercam/forward.h"
#include "filtercam/gantry.h"
#include "filtercam/sequencer.h"
#include "filtercam/transport_sim.h"
#include "sim_rig.h"
#include <linux/videodev2.h>

enum { W = 32, H = 24, NPIX = W * H, MAXPOS = 32 };
enum { APPROACH_UM = 500 }; /* the one-sided approach the axes are configured with (CONFIGURE_AXIS backlash_um) */
#define ORIGIN_MM 11.0      /* gantry coordinate of the head at x = y = 0 on S */

typedef struct rig {
    struct fcsim *sim;
    fc_gantry *gantry;
    fc_camera *camera;
    fc_sim_camera_config cam_cfg;
    fc_calibration cal;
} rig;

/* Controller, camera following its trigger or (trigger_line, on the fake's gpiochip1) a GPIO line — raw 12-bit
 * unless `irradiance`, the scene's light times `light` —, and the sensor's true calibration. */
static int rig_open_on(rig *r, int irradiance, const char *trigger_line, double light)
{
    memset(r, 0, sizeof *r);
    struct fcsim_config sc;
    fcsim_config_default(&sc, 0);
    r->gantry = sim_rig_open(&sc, &r->sim);
    if (!r->gantry) {
        return 0;
    }
    sim_rig_configure_approach_and_home(r->gantry, 2, APPROACH_UM);
    fc_sim_camera_config *c = &r->cam_cfg;
    EXPECT_OK(fc_sim_camera_config_default(c));
    c->sensor.width = W;
    c->sensor.height = H;
    c->sensor.pitch_x_mm = c->sensor.pitch_y_mm = 0.02;
    c->sensor.seed = 21;
    c->scene.forward.order = 3;
    c->scene.origin_mm[0] = c->scene.origin_mm[1] = -ORIGIN_MM;
    c->output_irradiance = (uint32_t)irradiance;
    c->scene.irradiance_scale = light;
    if (trigger_line) {
        snprintf(c->gpio_chip, sizeof c->gpio_chip, "gpiochip1");
        snprintf(c->gpio_line, sizeof c->gpio_line, "%s", trigger_line);
    }
    char err[FC_CAMERA_ERR_MAX] = "";
    EXPECT_OK(fc_camera_open_sim(r->sim, c, &r->camera, err, sizeof err));
    if (!r->camera) {
        fprintf(stderr, "camera: %s\n", err);
        return 0;
    }
    EXPECT_OK(fc_sensor_calibration(fc_camera_sim_sensor(r->camera), 1.0, &r->cal));
    snprintf(r->cal.id, sizeof r->cal.id, "sim-truth");
    return 1;
}

static int rig_open(rig *r, int irradiance)
{
    return rig_open_on(r, irradiance, NULL, 1.0);
}

static void rig_close(rig *r)
{
    fc_camera_close(r->camera);
    fc_gantry_close(r->gantry);
    fcsim_destroy(r->sim);
    fc_calibration_free(&r->cal);
}

/* What the writer saw, per position index. */
typedef struct record {
    rig *rig;
    fc_sequencer *seq; /* for abort/pause from the writer */
    int writes[MAXPOS];
    uint32_t attempts[MAXPOS];
    size_t order[MAXPOS], count;
    size_t written_at_pass[4]; /* positions written when the film of pass p was put in */
    int passes_seen;
    size_t abort_after, pause_after, drop_after; /* index; SIZE_MAX: never */
    double sum, sum2;
    size_t pixels;
    double max_head_err_mm;
    int host_trigger;           /* the host GPIO trigger: pulses timed on CLOCK_MONOTONIC */
    double min_gap_us;          /* host trigger: the shortest time from a pulse's edge to the next's */
    const double *requested_us; /* host trigger: the bracket's exposures (pulse widths) */
    double min_excess_us;       /* host trigger: the least a frame's exposure exceeds its pulse's width */
    fc_gpio *stray_gpio;        /* host trigger: its line pulsed once more after position stray_after */
    size_t stray_after;
    uint64_t first_pulse_us[MAXPOS]; /* controller time of each written bracket's pulse 0 */
    int check_side;                  /* count the axes not last stepped in + when a position is measured */
    unsigned wrong_side;
} record;

/* The noise-free irradiance at a head position, in e⁻/s of a unit-response pixel (the merge's unit). */
static void truth_phi(const rig *r, const double head_mm[2], double *out)
{
    const fc_sim_camera_config *c = &r->cam_cfg;
    const fc_scan_geometry g = {.h = c->scene.filter_h_mm,
                                .d = c->scene.d_mm,
                                .x0 = head_mm[0] - ORIGIN_MM,
                                .y0 = head_mm[1] - ORIGIN_MM,
                                .nx = 1,
                                .ny = 1,
                                .pitch_x = 0.02,
                                .pitch_y = 0.02,
                                .width = W,
                                .height = H};
    sim_rig_default_scene(&g, &c->scene.forward, out, NPIX);
    const double epw = fc_sensor_electrons_per_wm2(&c->sensor) * c->scene.irradiance_scale;
    for (size_t j = 0; j < NPIX; j++) {
        out[j] *= epw;
    }
}

static fc_result writer(void *user, const fc_seq_result *res, char *err, size_t errlen)
{
    record *rec = user;
    (void)err;
    (void)errlen;
    EXPECT(res->index < MAXPOS);
    EXPECT_EQ(res->width, W);
    EXPECT_EQ(res->height, H);
    rec->writes[res->index]++;
    rec->attempts[res->index] = res->attempts;
    rec->order[rec->count++] = res->index;
    rec->first_pulse_us[res->index] = res->trigger_device_us[0];
    for (int k = 0; k < 2; k++) {
        const double e = fabs(res->head_mm[k] - res->position->target_mm[k]);
        rec->max_head_err_mm = e > rec->max_head_err_mm ? e : rec->max_head_err_mm;
    }
    for (uint32_t k = 0; rec->host_trigger && k < res->frames; k++) {
        const double excess_us = res->exposure_us[k] - rec->requested_us[k];
        rec->min_excess_us = rec->count == 1 && k == 0 ? excess_us : fmin(rec->min_excess_us, excess_us);
    }
    for (uint32_t k = 1; k < res->frames; k++) {
        if (rec->host_trigger) {
            EXPECT_EQ(res->trigger_device_us[k], 0);
            const double gap_us = ((double)res->trigger_host_ns[k] - (double)res->trigger_host_ns[k - 1]) * 1e-3;
            rec->min_gap_us = rec->min_gap_us > 0 && rec->min_gap_us < gap_us ? rec->min_gap_us : gap_us;
        } else {
            EXPECT(res->trigger_device_us[k] > res->trigger_device_us[k - 1]);
        }
        EXPECT_EQ(res->sequence[k], res->sequence[k - 1] + 1);
    }
    static double phi[NPIX];
    truth_phi(rec->rig, res->head_mm, phi);
    for (size_t j = 0; j < NPIX; j++) {
        if (rec->rig->cal.defect[j]) {
            continue;
        }
        const double z = (res->irradiance[j] - phi[j]) / sqrt(res->variance[j]);
        rec->sum += z;
        rec->sum2 += z * z;
        rec->pixels++;
    }
    if (res->index == rec->drop_after) {
        EXPECT_OK(fc_camera_sim_drop_pulses(rec->rig->camera, 1)); /* lands in a later bracket */
    }
    if (res->index == rec->abort_after) {
        fc_seq_abort(rec->seq);
    }
    return FC_OK;
}

/* The measured callback: on the run's own thread, so a pause asked for here is seen before the next position (from
 * the writer, which runs behind, it could come after the last one). */
static void measured(void *user, size_t index, size_t written)
{
    record *rec = user;
    (void)written;
    for (unsigned a = 0; rec->check_side && a < 2; a++) { /* an unequal bracket: the head is still at the position */
        struct fcsim_axis_state st;
        EXPECT_EQ(fcsim_axis(rec->rig->sim, a, &st), FC_OK);
        rec->wrong_side += !st.dir;
    }
    if (index == rec->pause_after) {
        fc_seq_pause(rec->seq);
    }
    if (index == rec->stray_after) { /* a pulse of no bracket: its frame must not be taken for the next one's */
        EXPECT_OK(fc_gpio_trigger_pulse(rec->stray_gpio, 3000)); /* its edge > 3 ms before the next pulse's */
    }
}

static fc_result film(void *user, uint32_t pass, char *err, size_t errlen)
{
    record *rec = user;
    (void)err;
    (void)errlen;
    EXPECT(pass < 4);
    rec->written_at_pass[pass] = rec->count; /* the queue is drained: everything before is written */
    rec->passes_seen++;
    return FC_OK;
}

static void record_init(record *rec, rig *r)
{
    memset(rec, 0, sizeof *rec);
    rec->rig = r;
    rec->abort_after = rec->pause_after = rec->drop_after = rec->stray_after = SIZE_MAX;
}

/* A serpentine nx × ny grid around the head origin, `passes` times. */
static size_t grid(fc_seq_position *out, int nx, int ny, int passes)
{
    size_t k = 0;
    for (int p = 0; p < passes; p++) {
        for (int n = 0; n < ny; n++) {
            for (int i = 0; i < nx; i++) {
                const int m = n % 2 ? nx - 1 - i : i;
                out[k++] =
                    (fc_seq_position){.m = m,
                                      .n = n,
                                      .pass = (uint32_t)p,
                                      .target_mm = {ORIGIN_MM + 0.75 * (m - nx / 2), ORIGIN_MM + 0.75 * (n - ny / 2)}};
            }
        }
    }
    return k;
}

static void base_config(fc_seq_config *c, rig *r, record *rec, const fc_seq_position *pos, size_t n,
                        const double *exposures, uint32_t ne)
{
    fc_seq_config_init(c);
    c->gantry = r->gantry;
    c->camera = r->camera;
    c->calibration = &r->cal;
    c->positions = pos;
    c->position_count = n;
    c->exposures_us = exposures;
    c->exposure_count = ne;
    c->write = writer;
    c->write_user = rec;
    c->measured = measured;
    c->measured_user = rec;
    c->frame_timeout_ms = 2000;
}

static int drained_warnings(fc_sequencer *s, const char *needle)
{
    char w[FC_SEQ_MSG_MAX];
    int found = 0;
    while (fc_seq_next_warning(s, w, sizeof w)) {
        fprintf(stderr, "warning: %s\n", w);
        found += strstr(w, needle) != NULL;
    }
    return found;
}

/* Two passes of a 3 × 3 grid, a bracket of two exposures, two injected drops (one before the first bracket, one
 * during the scan). Every position is reached moving in +x and +y (the serpentine's rows in −x included): the
 * controller's one-sided approach, within the one MOVE of the position. */
static void test_scan_through_the_chain(void)
{
    rig r;
    if (!rig_open(&r, 0)) {
        return;
    }
    record rec;
    record_init(&rec, &r);
    rec.drop_after = 4;
    rec.check_side = 1;
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 3, 3, 2);
    const double exposures[2] = {100, 400}; /* the LED gives about 1.7e7 e⁻/s per pixel */
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 2);
    c.change_pass = film;
    c.pass_user = &rec;
    c.slide_output = 1;
    fc_sequencer *s = NULL;
    char err[FC_SEQ_MSG_MAX] = "";
    EXPECT_OK(fc_seq_create(&c, &s, err, sizeof err));
    if (!s) {
        fprintf(stderr, "%s\n", err);
        rig_close(&r);
        return;
    }
    rec.seq = s;
    EXPECT_OK(fc_camera_sim_drop_pulses(r.camera, 1)); /* pulse 0 of the first bracket */
    const fc_result rc = fc_seq_run(s);
    EXPECT_OK(rc);
    if (rc != FC_OK) {
        fprintf(stderr, "run: %s\n", fc_seq_last_error(s));
    }
    fc_seq_progress p;
    fc_seq_get_progress(s, &p);
    EXPECT_EQ(p.state, FC_SEQ_DONE);
    EXPECT_EQ(p.measured, n);
    EXPECT_EQ(p.written, n);
    EXPECT_EQ(p.retries, 2);
    EXPECT_EQ(rec.count, n);
    uint32_t extra = 0;
    for (size_t i = 0; i < n; i++) {
        EXPECT_EQ(rec.writes[i], 1);
        EXPECT_EQ(rec.order[i], i); /* in plan order */
        extra += rec.attempts[i] - 1;
    }
    EXPECT_EQ(rec.attempts[0], 2);
    EXPECT_EQ(extra, 2);
    EXPECT_EQ(drained_warnings(s, "bracket fired again"), 2);
    EXPECT_EQ(rec.passes_seen, 2);
    EXPECT_EQ(rec.written_at_pass[0], 0);
    EXPECT_EQ(rec.written_at_pass[1], 9);
    fcp_aux_state_msg_t aux;
    EXPECT_EQ(fc_gantry_get_aux(r.gantry, &aux), 0);
    EXPECT_EQ(aux.outputs & 2u, 2u); /* pass 1: the slide's output set */
    EXPECT(rec.max_head_err_mm < 1e-9);
    EXPECT_EQ(rec.wrong_side, 0);
    const double mean = rec.sum / (double)rec.pixels, var = rec.sum2 / (double)rec.pixels - mean * mean;
    fprintf(stderr, "normalised residuals over %zu pixels: mean %+.4f, variance %.4f\n", rec.pixels, mean, var);
    EXPECT(fabs(mean) < 0.03);
    EXPECT(fabs(var - 1.0) < 0.08);
    fc_seq_destroy(s);
    rig_close(&r);
}

/* A burst's frames are matched while the next move runs: a rejected burst is found with the head on its way to the
 * next position, and must be fired again at its own position. Pulse 0 of the first bracket is lost; position 1's
 * first bracket (fired meanwhile) is discarded, the head goes back (one-sided, from below) to position 0 and fires
 * again there, then position 1 is measured afresh. */
static void test_deferred_match_moves_back(void)
{
    rig r;
    if (!rig_open(&r, 0)) {
        return;
    }
    record rec;
    record_init(&rec, &r);
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 3, 2, 1);
    const double exposures[2] = {300, 300}; /* one burst: its frames are matched during the next move */
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 2);
    fc_sequencer *s = NULL;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    if (!s) {
        rig_close(&r);
        return;
    }
    EXPECT_OK(fc_camera_sim_drop_pulses(r.camera, 1));
    const fc_result rc = fc_seq_run(s);
    EXPECT_OK(rc);
    if (rc != FC_OK) {
        fprintf(stderr, "run: %s\n", fc_seq_last_error(s));
    }
    fc_seq_progress p;
    fc_seq_get_progress(s, &p);
    EXPECT_EQ(p.written, n);
    EXPECT_EQ(p.retries, 1);
    EXPECT_EQ(rec.count, n);
    for (size_t i = 0; i < n; i++) {
        EXPECT_EQ(rec.writes[i], 1);
        EXPECT_EQ(rec.order[i], i);
        EXPECT_EQ(rec.attempts[i], i == 0 ? 2u : 1u);
        if (i > 0) { /* position 1 fired only after position 0's retry */
            EXPECT(rec.first_pulse_us[i] > rec.first_pulse_us[i - 1]);
        }
    }
    EXPECT(rec.max_head_err_mm < 1e-9); /* every bracket, the retried one too, fired at its own position */
    EXPECT_EQ(drained_warnings(s, "position (0, 0) pass 0"), 1);
    const double mean = rec.sum / (double)rec.pixels, var = rec.sum2 / (double)rec.pixels - mean * mean;
    EXPECT(fabs(mean) < 0.05);
    EXPECT(fabs(var - 1.0) < 0.1);
    fc_seq_destroy(s);
    rig_close(&r);
}

typedef struct runner {
    fc_sequencer *seq;
    fc_result rc;
} runner;

static void *run_thread(void *arg)
{
    runner *t = arg;
    t->rc = fc_seq_run(t->seq);
    return NULL;
}

/* Abort from the writer: a prefix is written and nothing after it; a second sequencer over the rest (with a pause
 * on the way, and a burst of equal exposures) completes the scan, each position written once. */
static void test_abort_pause_resume(void)
{
    rig r;
    if (!rig_open(&r, 0)) {
        return;
    }
    record rec;
    record_init(&rec, &r);
    rec.abort_after = 2;
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 4, 2, 1);
    const double exposures[2] = {300, 300};
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 2);
    fc_sequencer *s = NULL;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    if (!s) {
        rig_close(&r);
        return;
    }
    rec.seq = s;
    EXPECT_RC(fc_seq_run(s), FC_ERR_INTERRUPTED);
    EXPECT(strstr(fc_seq_last_error(s), "aborted after") != NULL);
    fc_seq_progress p;
    fc_seq_get_progress(s, &p);
    EXPECT_EQ(p.written, rec.count);
    EXPECT_EQ(p.measured, rec.count); /* nothing measured is lost */
    EXPECT(rec.count >= 3 && rec.count <= 5);
    for (size_t i = 0; i < rec.count; i++) {
        EXPECT_EQ(rec.order[i], i);
    }
    EXPECT_RC(fc_seq_run(s), FC_ERR_STATE);
    fc_seq_destroy(s);

    const size_t done = rec.count;
    rec.abort_after = SIZE_MAX;
    base_config(&c, &r, &rec, pos + done, n - done, exposures, 2);
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    rec.seq = s;
    rec.pause_after = 0; /* the first of the rest: index 0 of this run */
    runner t = {s, FC_ERR_STATE};
    pthread_t th;
    EXPECT_EQ(pthread_create(&th, NULL, run_thread, &t), 0);
    /* Wait (bounded) until the run holds; while held, nothing is measured. */
    fc_seq_get_progress(s, &p);
    for (int i = 0; i < 20000 && p.state != FC_SEQ_PAUSED; i++) {
        const struct timespec tick = {0, 1000000};
        nanosleep(&tick, NULL);
        fc_seq_get_progress(s, &p);
    }
    EXPECT_EQ(p.state, FC_SEQ_PAUSED);
    EXPECT(p.measured < n - done);
    fc_seq_resume(s);
    EXPECT_EQ(pthread_join(th, NULL), 0);
    EXPECT_OK(t.rc);
    fc_seq_get_progress(s, &p);
    EXPECT_EQ(p.written, n - done);
    fc_seq_destroy(s);
    /* this run's indices are relative to its own positions */
    EXPECT_EQ(rec.count, n);
    for (size_t i = 0; i < n - done; i++) {
        EXPECT_EQ(rec.order[done + i], i);
    }
    rig_close(&r);
}

static fc_result failing_writer(void *user, const fc_seq_result *res, char *err, size_t errlen)
{
    (void)user;
    snprintf(err, errlen, "disk full writing position (%d, %d)", res->position->m, res->position->n);
    return FC_ERR_NO_SPACE;
}

static void test_failures(void)
{
    rig r;
    if (!rig_open(&r, 0)) {
        return;
    }
    record rec;
    record_init(&rec, &r);
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 2, 2, 1);
    const double exposures[1] = {300};
    fc_seq_config c;
    char err[FC_SEQ_MSG_MAX] = "";
    fc_sequencer *s = NULL;

    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.write = NULL;
    EXPECT_RC(fc_seq_create(&c, &s, err, sizeof err), FC_ERR_NULL_ARGUMENT);
    EXPECT(strstr(err, "write") != NULL);
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.queue_depth = 0;
    EXPECT_RC(fc_seq_create(&c, &s, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "queue_depth") != NULL);

    /* Frames that never match: every bracket loses a pulse — position 0's first, position 1's (fired while
     * position 0's frames are matched) and position 0's retry; after 1 + retries brackets the run fails, nothing
     * written. */
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.retries = 1;
    c.frame_timeout_ms = 300;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    EXPECT_OK(fc_camera_sim_drop_pulses(r.camera, 3));
    EXPECT_RC(fc_seq_run(s), FC_ERR_IO);
    EXPECT(strstr(fc_seq_last_error(s), "did not match in 2 brackets") != NULL);
    EXPECT_EQ(rec.count, 0);
    fc_seq_destroy(s);

    /* The writer's failure ends the run with its message. */
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.write = failing_writer;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    EXPECT_RC(fc_seq_run(s), FC_ERR_NO_SPACE);
    EXPECT(strstr(fc_seq_last_error(s), "disk full writing position (0, 0)") != NULL);
    fc_seq_destroy(s);

    /* A calibration of another size. */
    fc_calibration small;
    EXPECT_OK(fc_calibration_init(&small, 16, 12, 60));
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.calibration = &small;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    EXPECT_RC(fc_seq_run(s), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(fc_seq_last_error(s), "32x24") != NULL);
    fc_seq_destroy(s);
    fc_calibration_free(&small);
    rig_close(&r);

    /* A camera that delivers no raw samples. */
    if (!rig_open(&r, 1)) {
        return;
    }
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    EXPECT_RC(fc_seq_run(s), FC_ERR_UNSUPPORTED);
    EXPECT(strstr(fc_seq_last_error(s), "raw") != NULL);
    fc_seq_destroy(s);
    rig_close(&r);
}

/* ---------------------------------------------------------------- a V4L2 camera (the ioctl fake) */

/* The fake's "sensor": one frame per trigger pulse of the simulated controller, made when the pulse has ended and
 * stamped, like the fake's other frames, with its start of exposure: the pulse's rising edge mapped to the host
 * clock, however late this thread comes round (as a driver's timestamp is); pulse `lose` (absolute index) is lost by
 * the driver instead (a sequence gap). `loopback`: stamped with the pulse's falling edge (an end-of-frame stamp, as
 * the VM's gadget writes into v4l2loopback), and pulse `lose` is delivered but stamped 50 ms late instead. */
typedef struct feeder {
    struct fcsim *sim;
    fc_gantry *gantry;           /* maps a pulse's edge to the host clock */
    uint64_t next, lose, unplug; /* the pulse whose frame is lost; the pulse at which the node disappears */
    int loopback;
    int stop;
    pthread_mutex_t mu;
} feeder;

static void *feed(void *arg)
{
    feeder *f = arg;
    for (;;) {
        pthread_mutex_lock(&f->mu);
        const int stop = f->stop;
        pthread_mutex_unlock(&f->mu);
        if (stop) {
            return NULL;
        }
        struct fcsim_trigger_pulse p;
        if (fcsim_trigger_log(f->sim, f->next, &p, 1) == 1 && p.end_us != 0) {
            const uint64_t edge_us = p.device_start_us + (f->loopback ? p.end_us - p.start_us : 0);
            const int64_t late_us = f->loopback && f->next == f->lose ? 50000 : 0;
            if (f->next == f->unplug) {
                fake_v4l2_remove(); /* the camera unplugged: every later call fails with ENODEV */
            } else if (f->next == f->lose && !f->loopback) {
                fake_v4l2_skip(1);
            } else {
                int64_t host_us = 0;
                double bound = 0;
                if (fc_gantry_device_to_host(f->gantry, edge_us, &host_us, &bound) == FC_OK) {
                    fake_v4l2_produce_at((host_us + late_us) * 1000);
                } else {
                    fake_v4l2_produce(1);
                }
            }
            f->next++;
            continue;
        }
        const struct timespec tick = {0, 100000};
        nanosleep(&tick, NULL);
    }
}

static fc_result count_writes(void *user, const fc_seq_result *res, char *err, size_t errlen)
{
    record *rec = user;
    (void)err;
    (void)errlen;
    rec->order[rec->count++] = res->index;
    rec->attempts[res->index] = res->attempts;
    EXPECT_EQ(res->frames, 2);
    EXPECT_EQ(res->sequence[1], res->sequence[0] + 1);
    EXPECT_NEAR(res->exposure_us[0], 200, 0);
    EXPECT_EQ(res->hdr.pixels, 64 * 8);
    return FC_OK;
}

/* The same core over the V4L2 backend (at its ioctl boundary) and a real-time simulated controller: frames are
 * matched by their kernel timestamps mapped to the controller's clock; a frame the driver loses is caught (a
 * timeout: the bracket is fired again). `loopback`: a device without trigger and exposure controls (as
 * v4l2loopback), run in free-run mode — its frames are matched all the same, exposed for the pulse's width; its
 * buffers leave the timestamp untyped, as v4l2loopback 0.12.7's (end of frame; opened with clock=monotonic), and a
 * frame stamped 50 ms from its pulse's end is rejected and fired again. 2 × 2 positions of a bracket of two, pulse 3
 * (position 1's second frame) lost and that bracket fired again. With `unplug` the node disappears at pulse 4
 * (position 2's first) instead: the run ends with FC_ERR_DISCONNECTED naming the camera, positions 0 and 1 written,
 * nothing after them. */
static void test_v4l2_camera(int loopback, int unplug)
{
    struct fcsim_config sc;
    fcsim_config_default(&sc, 0);
    sc.clock = FCSIM_CLOCK_REALTIME;
    struct fcsim *sim = NULL;
    fc_gantry *g = sim_rig_open(&sc, &sim);
    if (!g) {
        return;
    }
    sim_rig_configure_approach_and_home(g, 2, APPROACH_UM);
    fake_v4l2_config fc = {.formats = {V4L2_PIX_FMT_Y16},
                           .nformats = 1,
                           .width = 64,
                           .height = 8,
                           .trigger_menu = !loopback,
                           .no_exposure = loopback,
                           .no_gain = loopback,
                           .untyped_stamps = loopback};
    fake_v4l2_reset(&fc);
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX] = "";
    EXPECT_OK(fc_camera_open_v4l2_sys(loopback ? "v4l2:" FAKE_V4L2_PATH "?clock=monotonic" : "v4l2:" FAKE_V4L2_PATH,
                                      &fake_v4l2_sys, &cam, err, sizeof err));
    if (!cam) {
        fprintf(stderr, "v4l2: %s\n", err);
        return;
    }
    fc_calibration cal;
    EXPECT_OK(fc_calibration_init(&cal, 64, 8, 0));
    snprintf(cal.id, sizeof cal.id, "fake-v4l2");
    const uint64_t first = fcsim_trigger_count(sim);
    feeder f = {.sim = sim,
                .gantry = g,
                .next = first,
                .lose = unplug ? UINT64_MAX : first + 3,
                .unplug = unplug ? first + 4 : UINT64_MAX,
                .loopback = loopback};
    pthread_mutex_init(&f.mu, NULL);
    pthread_t th;
    EXPECT_EQ(pthread_create(&th, NULL, feed, &f), 0);
    rig r = {.sim = sim, .gantry = g, .camera = cam};
    record rec;
    record_init(&rec, &r);
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 2, 2, 1);
    const double exposures[2] = {200, 200};
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 2);
    c.calibration = &cal;
    c.write = count_writes;
    c.trigger = loopback ? FC_TRIGGER_FREE_RUN : FC_TRIGGER_EXTERNAL;
    c.readout_us = 100000;        /* pulses 100 ms apart: far more than the frames' timestamp lag */
    c.match_tolerance_us = 20000; /* the clock estimate's bound (the feeder's own lag does not count: it stamps
                                   * each frame at its pulse's edge, as a driver would) */
    c.frame_timeout_ms = 1000;
    fc_sequencer *s = NULL;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    const fc_result rc = s ? fc_seq_run(s) : FC_ERR_STATE;
    if (unplug) {
        EXPECT_EQ(rc, FC_ERR_DISCONNECTED);
        EXPECT(s && strstr(fc_seq_last_error(s), "camera: ") && strstr(fc_seq_last_error(s), "the camera is gone"));
        EXPECT_EQ(rec.count, 2); /* the positions before the unplug, complete and in order */
        EXPECT_EQ(rec.order[0], 0);
        EXPECT_EQ(rec.order[1], 1);
    } else {
        EXPECT_OK(rc);
        EXPECT_EQ(rec.count, n);
        EXPECT_EQ(rec.attempts[1], 2);
        EXPECT_EQ(drained_warnings(s, "bracket fired again"), 1);
    }
    if (rc != FC_OK && s) {
        fprintf(stderr, "run: %s\n", fc_seq_last_error(s));
    }
    fc_seq_progress p;
    if (s) {
        fc_seq_get_progress(s, &p);
        EXPECT_EQ(p.retries, unplug ? 0u : 1u); /* pulse 3 was lost, or (loopback) stamped late */
        EXPECT_EQ(p.written, rec.count);
    }
    fc_seq_destroy(s);
    pthread_mutex_lock(&f.mu);
    f.stop = 1;
    pthread_mutex_unlock(&f.mu);
    EXPECT_EQ(pthread_join(th, NULL), 0);
    pthread_mutex_destroy(&f.mu);
    fc_calibration_free(&cal);
    fc_camera_close(cam);
    fc_gantry_close(g);
    fcsim_destroy(sim);
}

/* The host GPIO trigger: the sequencer pulses CAM_TRIGGER of the fake chip after each settled move; the simulated
 * camera makes a frame of each pulse it reads on SIMCAM_TRIGGER (wired to CAM_TRIGGER), at the head position of the
 * simulated steppers. Timed by the host's own pulse times (camera in EXTERNAL mode), or (`strobe`) by CAM_STROBE's
 * edges with the camera in PULSE_WIDTH mode: the fake chip's edges come from a Python handler, so the widths
 * the camera sees are the requested ones plus up to milliseconds — each frame reports its own, the merge uses it, and
 * the light is dimmed (and the exposures long) so that none saturates. Pulse 0 of the first bracket is lost (caught
 * by its frame's timeout, fired again); a stray pulse between positions 2 and 3 is caught by time (the stray frame
 * lies before pulse 0's edge; with the strobe, its edge comes before the pulse) and position 3 fired again; the
 * controller fires no pulse; every frame is rendered where its bracket was measured (the merged irradiance agrees
 * with the truth there). */
static void test_gpio_trigger(int strobe)
{
    rig r;
    if (!rig_open_on(&r, 0, "SIMCAM_TRIGGER", strobe ? 0.05 : 1.0)) {
        return;
    }
    fc_gpio_config gc = {.consumer = "filtercam-test"};
    gc.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "CAM_TRIGGER"};
    if (strobe) {
        gc.lines[FC_GPIO_STROBE] = (fc_gpio_line_config){.chip = "fake-soc", .line = "CAM_STROBE"};
    }
    fc_gpio *gpio = NULL;
    char err[FC_SEQ_MSG_MAX] = "";
    EXPECT_OK(fc_gpio_open(&gc, &gpio, err, sizeof err));
    record rec;
    record_init(&rec, &r);
    rec.host_trigger = 1;
    rec.stray_gpio = gpio;
    rec.stray_after = 2;
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 3, 2, 1);
    const double exposures[2] = {strobe ? 1000 : 100, strobe ? 4000 : 400};
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 2);
    c.gpio = gpio;
    c.trigger = strobe ? FC_TRIGGER_PULSE_WIDTH : FC_TRIGGER_EXTERNAL;
    rec.requested_us = exposures;
    c.frame_timeout_ms = 1000;
    fc_sequencer *s = NULL;
    EXPECT_OK(fc_seq_create(&c, &s, err, sizeof err));
    if (!s || !gpio) {
        fprintf(stderr, "%s\n", err);
        fc_gpio_close(gpio);
        rig_close(&r);
        return;
    }
    rec.seq = s;
    const uint64_t controller_pulses = fcsim_trigger_count(r.sim);
    EXPECT_OK(fc_camera_sim_drop_pulses(r.camera, 1));
    const fc_result rc = fc_seq_run(s);
    EXPECT_OK(rc);
    if (rc != FC_OK) {
        fprintf(stderr, "run: %s\n", fc_seq_last_error(s));
    }
    EXPECT_EQ(fcsim_trigger_count(r.sim), controller_pulses); /* the host fired every pulse */
    fc_seq_progress p;
    fc_seq_get_progress(s, &p);
    EXPECT_EQ(p.written, n);
    EXPECT_EQ(p.retries, 2);
    EXPECT_EQ(rec.count, n);
    for (size_t i = 0; i < n; i++) {
        EXPECT_EQ(rec.writes[i], 1);
        EXPECT_EQ(rec.order[i], i);
        EXPECT_EQ(rec.attempts[i], i == 0 || i == 3 ? 2u : 1u);
    }
    EXPECT(rec.max_head_err_mm < 1e-9);
    EXPECT(rec.min_gap_us >= exposures[0]); /* pulse 1 began after pulse 0 had ended */
    /* the camera saw each pulse at least as long as the host held the line (PULSE_WIDTH: its exposure) */
    EXPECT(rec.min_excess_us >= 0);
    fprintf(stderr, "least exposure beyond the pulse width: %.1f µs\n", rec.min_excess_us);
    char w[FC_SEQ_MSG_MAX];
    int lost = 0, stray = 0;
    while (fc_seq_next_warning(s, w, sizeof w)) {
        fprintf(stderr, "warning: %s\n", w);
        lost += strstr(w, "(0, 0) pass 0: frame 0 of the bracket did not arrive") != NULL;
        stray += strstr(w, strobe ? "(2, 1) pass 0: a strobe edge" : "(2, 1) pass 0: frame 6 is -") != NULL;
    }
    EXPECT_EQ(lost, 1);
    EXPECT_EQ(stray, 1);
    const double mean = rec.sum / (double)rec.pixels, var = rec.sum2 / (double)rec.pixels - mean * mean;
    fprintf(stderr, "GPIO trigger (%s): normalised residuals over %zu pixels: mean %+.4f, variance %.4f\n",
            strobe ? "strobe edges" : "host pulse times", rec.pixels, mean, var);
    EXPECT(fabs(mean) < 0.05);
    EXPECT(fabs(var - 1.0) < 0.1);
    fc_seq_destroy(s);
    fc_gpio_close(gpio);
    rig_close(&r);
}

/* A GPIO handle without a trigger line is refused, naming the role. */
static void test_gpio_without_trigger_line(void)
{
    rig r;
    if (!rig_open_on(&r, 0, "SIMCAM_TRIGGER", 1.0)) {
        return;
    }
    fc_gpio_config gc = {0};
    gc.lines[FC_GPIO_STROBE] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "CAM_STROBE"};
    fc_gpio *gpio = NULL;
    EXPECT_OK(fc_gpio_open(&gc, &gpio, NULL, 0));
    record rec;
    record_init(&rec, &r);
    fc_seq_position pos[MAXPOS];
    const size_t n = grid(pos, 2, 2, 1);
    const double exposures[1] = {100};
    fc_seq_config c;
    base_config(&c, &r, &rec, pos, n, exposures, 1);
    c.gpio = gpio;
    fc_sequencer *s = NULL;
    EXPECT_OK(fc_seq_create(&c, &s, NULL, 0));
    if (s) {
        EXPECT_EQ(fc_seq_run(s), FC_ERR_INVALID_ARGUMENT);
        EXPECT(strstr(fc_seq_last_error(s), "no trigger line (TRIGGER role)") != NULL);
        EXPECT_EQ(rec.count, 0);
    }
    fc_seq_destroy(s);
    fc_gpio_close(gpio);
    rig_close(&r);
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "gpio") == 0) { /* under sim/umockdev/run_gpio.py */
        test_gpio_trigger(0);
        test_gpio_trigger(1);
        test_gpio_without_trigger_line();
        TEST_DONE();
    }
    test_scan_through_the_chain();
    test_abort_pause_resume();
    test_deferred_match_moves_back();
    test_failures();
    test_v4l2_camera(0, 0);
    test_v4l2_camera(1, 0);
    test_v4l2_camera(0, 1);
    TEST_DONE();
}
