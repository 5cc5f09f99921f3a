/* The scan sequencer's core (filtercam/sequencer.h): the measuring loop on the caller's thread, the HDR merge and
 * the writer on a worker thread fed by a bounded ring of position slots.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "filtercam/sequencer.h"

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "errmsg.h"
#include "fcproto/codes.h"

#define WARN_KEEP 64
#define DRAIN_MS  200 /* after a rejected bracket: how long the camera is emptied of its stray frames */

typedef struct seq_slot {
    size_t index;
    uint32_t attempts;
    uint32_t taken; /* frames of the bracket taken from the camera so far */
    uint16_t move_id;
    double head_mm[2];
    double exposure_us[FC_HDR_MAX_FRAMES];
    uint64_t trigger_us[FC_HDR_MAX_FRAMES];
    uint64_t sequence[FC_HDR_MAX_FRAMES];
    int64_t edge_ns[FC_HDR_MAX_FRAMES][2]; /* host GPIO trigger: each pulse's rising edge lies in [0] .. [1] */
    uint16_t *raw;                         /* frames × pixels */
    float *irradiance, *variance;
} seq_slot;

struct fc_sequencer {
    fc_seq_config cfg;
    fc_seq_position *positions;
    double exposures_us[FC_HDR_MAX_FRAMES];
    int has_strobe; /* host GPIO trigger: the handle has a STROBE line, whose edges time the pulses */
    uint32_t width, height;
    size_t pixels;
    int equal_exposures; /* one burst per bracket */
    uint16_t next_move_id;
    double here_mm[2];
    double exposure_set_us; /* the camera's exposure now (EXTERNAL mode) */
    fc_gantry_stats link;   /* at the last position, for the retransmission warnings */

    pthread_mutex_t mu;
    pthread_cond_t cv; /* slots, pause, abort, state */
    seq_slot *slots;
    uint32_t nslots, head, count; /* ring: the producer fills head, the worker takes (head − count) */
    int worker_stop, paused, aborted, ran;
    fc_result worker_rc;
    char worker_err[FC_SEQ_MSG_MAX];
    fc_seq_progress progress;
    char warn[WARN_KEEP][FC_SEQ_MSG_MAX];
    uint32_t warn_first, warn_count;
    char err[FC_SEQ_MSG_MAX];
};

void fc_seq_config_init(fc_seq_config *c)
{
    memset(c, 0, sizeof *c);
    c->slide_output = -1;
    c->axis_x = 0;
    c->axis_y = 1;
    c->trigger = FC_TRIGGER_PULSE_WIDTH;
    c->readout_us = 1000;
    c->retries = 3;
    c->queue_depth = 2;
    c->frame_timeout_ms = 5000;
    c->move_timeout_ms = 120000;
    c->match_tolerance_us = 1000;
    fc_hdr_options_default(&c->hdr);
}

static fc_result check_config(const fc_seq_config *c, char *err, size_t errlen)
{
    if (!c->gantry || !c->camera || !c->calibration || !c->positions || !c->exposures_us || !c->write) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT,
                       "sequencer: gantry, camera, calibration, positions, exposures_us and write are required");
    }
    if (c->position_count == 0) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: position_count is 0 (nothing to measure)");
    }
    if (c->exposure_count < 1 || c->exposure_count > FC_HDR_MAX_FRAMES) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: exposure_count %u is outside 1 .. %d",
                       c->exposure_count, FC_HDR_MAX_FRAMES);
    }
    for (uint32_t i = 0; i < c->exposure_count; i++) {
        if (!(c->exposures_us[i] >= 1 && c->exposures_us[i] <= 1e6)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                           "sequencer: exposures_us[%u] = %g is outside 1 .. 1000000 µs (the trigger pulse range)", i,
                           c->exposures_us[i]);
        }
    }
    if (c->trigger != FC_TRIGGER_PULSE_WIDTH && c->trigger != FC_TRIGGER_EXTERNAL &&
        c->trigger != FC_TRIGGER_FREE_RUN) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "sequencer: trigger must be pulse-width, external or free-run");
    }
    if (c->axis_x > 3 || c->axis_y > 3 || c->axis_x == c->axis_y) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: axis_x %u and axis_y %u must differ, 0 .. 3",
                       c->axis_x, c->axis_y);
    }
    if (c->slide_output < -1 || c->slide_output > 3) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: slide_output %d is outside -1 .. 3",
                       c->slide_output);
    }
    if (c->queue_depth < 1 || c->queue_depth > 16) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: queue_depth %u is outside 1 .. 16",
                       c->queue_depth);
    }
    if (!(c->match_tolerance_us >= 0) || c->frame_timeout_ms <= 0 || c->move_timeout_ms <= 0) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "sequencer: match_tolerance_us must be >= 0, the timeouts > 0");
    }
    char cerr[160] = "";
    fc_result rc = fc_calibration_check(c->calibration, cerr, sizeof cerr);
    if (rc != FC_OK) {
        return fc_fail(err, errlen, rc, "sequencer: calibration: %s", cerr);
    }
    for (size_t i = 0; i < c->position_count; i++) {
        if (!isfinite(c->positions[i].target_mm[0]) || !isfinite(c->positions[i].target_mm[1])) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "sequencer: position %zu has a non-finite target", i);
        }
    }
    return FC_OK;
}

fc_result fc_seq_create(const fc_seq_config *cfg, fc_sequencer **out, char *err, size_t errlen)
{
    if (!cfg || !out) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "sequencer: cfg and out are required");
    }
    *out = NULL;
    fc_result rc = check_config(cfg, err, errlen);
    if (rc != FC_OK) {
        return rc;
    }
    fc_sequencer *s = calloc(1, sizeof *s);
    if (!s || !(s->positions = malloc(cfg->position_count * sizeof *s->positions))) {
        free(s);
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "sequencer: out of memory");
    }
    s->cfg = *cfg;
    memcpy(s->positions, cfg->positions, cfg->position_count * sizeof *s->positions);
    memcpy(s->exposures_us, cfg->exposures_us, cfg->exposure_count * sizeof *s->exposures_us);
    s->cfg.positions = s->positions;
    s->cfg.exposures_us = s->exposures_us;
    if (s->cfg.camera_buffers == 0) {
        s->cfg.camera_buffers = cfg->exposure_count + 2;
    }
    s->equal_exposures = 1;
    for (uint32_t i = 1; i < cfg->exposure_count; i++) {
        s->equal_exposures &= s->exposures_us[i] == s->exposures_us[0];
    }
    s->next_move_id = 1;
    s->progress.total = cfg->position_count;
    if (pthread_mutex_init(&s->mu, NULL) != 0 || fc_cond_init_mono(&s->cv) != 0) {
        free(s->positions);
        free(s);
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "sequencer: cannot create a mutex");
    }
    *out = s;
    return FC_OK;
}

static void free_slots(fc_sequencer *s)
{
    for (uint32_t i = 0; i < s->nslots; i++) {
        free(s->slots[i].raw);
        free(s->slots[i].irradiance);
        free(s->slots[i].variance);
    }
    free(s->slots);
    s->slots = NULL;
    s->nslots = 0;
}

void fc_seq_destroy(fc_sequencer *s)
{
    if (!s) {
        return;
    }
    free_slots(s);
    pthread_cond_destroy(&s->cv);
    pthread_mutex_destroy(&s->mu);
    free(s->positions);
    free(s);
}

void fc_seq_pause(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    s->paused = 1;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

void fc_seq_resume(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    s->paused = 0;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

void fc_seq_abort(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    s->aborted = 1;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

void fc_seq_get_progress(fc_sequencer *s, fc_seq_progress *out)
{
    pthread_mutex_lock(&s->mu);
    *out = s->progress;
    pthread_mutex_unlock(&s->mu);
}

int fc_seq_next_warning(fc_sequencer *s, char *buf, size_t len)
{
    pthread_mutex_lock(&s->mu);
    const int have = s->warn_count > 0;
    if (have) {
        snprintf(buf, len, "%s", s->warn[s->warn_first]);
        s->warn_first = (s->warn_first + 1) % WARN_KEEP;
        s->warn_count--;
    }
    pthread_mutex_unlock(&s->mu);
    return have;
}

const char *fc_seq_last_error(const fc_sequencer *s)
{
    return s->err;
}

static void warn(fc_sequencer *s, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void warn(fc_sequencer *s, const char *fmt, ...)
{
    pthread_mutex_lock(&s->mu);
    if (s->warn_count == WARN_KEEP) { /* full: the oldest goes, the counter keeps it */
        s->warn_first = (s->warn_first + 1) % WARN_KEEP;
        s->warn_count--;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->warn[(s->warn_first + s->warn_count) % WARN_KEEP], FC_SEQ_MSG_MAX, fmt, ap);
    va_end(ap);
    s->warn_count++;
    s->progress.warnings++;
    pthread_mutex_unlock(&s->mu);
}

static void set_state(fc_sequencer *s, fc_seq_state st)
{
    pthread_mutex_lock(&s->mu);
    s->progress.state = st;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

/* ---------------------------------------------------------------- the worker: merge and write */

static void *worker_main(void *arg)
{
    fc_sequencer *s = arg;
    const fc_seq_config *c = &s->cfg;
    pthread_mutex_lock(&s->mu);
    for (;;) {
        while (s->count == 0 && !s->worker_stop) {
            pthread_cond_wait(&s->cv, &s->mu);
        }
        if (s->count == 0) {
            break;
        }
        seq_slot *slot = &s->slots[(s->head + s->nslots - s->count) % s->nslots];
        const int failed = s->worker_rc != FC_OK;
        pthread_mutex_unlock(&s->mu);
        fc_result rc = FC_OK;
        char err[FC_SEQ_MSG_MAX] = "";
        double merge_s = 0, write_s = 0;
        if (!failed) {
            const fc_seq_position *p = &s->positions[slot->index];
            fc_hdr_frame frames[FC_HDR_MAX_FRAMES];
            fc_seq_result r = {.index = slot->index,
                               .position = p,
                               .width = s->width,
                               .height = s->height,
                               .irradiance = slot->irradiance,
                               .variance = slot->variance,
                               .frames = c->exposure_count,
                               .head_mm = {slot->head_mm[0], slot->head_mm[1]},
                               .move_id = slot->move_id,
                               .attempts = slot->attempts};
            const uint16_t *raw[FC_HDR_MAX_FRAMES];
            for (uint32_t k = 0; k < c->exposure_count; k++) {
                raw[k] = slot->raw + (size_t)k * s->pixels;
                frames[k] = (fc_hdr_frame){raw[k], s->width, slot->exposure_us[k] * 1e-6};
                r.exposure_us[k] = slot->exposure_us[k];
                r.trigger_device_us[k] = slot->trigger_us[k];
                r.trigger_host_ns[k] = c->gpio ? (uint64_t)slot->edge_ns[k][0] : 0;
                r.sequence[k] = slot->sequence[k];
            }
            r.raw = raw;
            const int64_t t0 = fc_mono_us();
            char herr[160] = "";
            rc = fc_hdr_merge(c->calibration, frames, c->exposure_count, &c->hdr, slot->irradiance, slot->variance,
                              s->width, &r.hdr, herr, sizeof herr);
            const int64_t t1 = fc_mono_us();
            merge_s = (double)(t1 - t0) * 1e-6;
            if (rc != FC_OK) {
                snprintf(err, sizeof err, "position (%d, %d): HDR merge: %s", p->m, p->n, herr);
            } else {
                if (r.hdr.saturated > 0) {
                    warn(s, "position (%d, %d) pass %u: %llu pixel(s) saturated in every frame of the bracket", p->m,
                         p->n, p->pass, (unsigned long long)r.hdr.saturated);
                }
                rc = c->write(c->write_user, &r, err, sizeof err);
                if (rc != FC_OK && !err[0]) {
                    snprintf(err, sizeof err, "position (%d, %d): the writer failed: %s", p->m, p->n,
                             fc_result_message(rc));
                }
            }
            write_s = (double)(fc_mono_us() - t1) * 1e-6;
        }
        pthread_mutex_lock(&s->mu);
        if (rc != FC_OK && s->worker_rc == FC_OK) {
            s->worker_rc = rc;
            snprintf(s->worker_err, sizeof s->worker_err, "%s", err);
        }
        if (!failed && rc == FC_OK) {
            s->progress.written++;
        }
        s->progress.merge_s += merge_s;
        s->progress.write_s += write_s;
        s->count--;
        pthread_cond_broadcast(&s->cv);
    }
    pthread_mutex_unlock(&s->mu);
    return NULL;
}

/* A free slot for the producer, `ahead` slots after the head (1: the head holds a position whose frames are still
 * being taken), or NULL when the worker failed (its error then is the run's). */
static seq_slot *claim_slot(fc_sequencer *s, uint32_t ahead)
{
    pthread_mutex_lock(&s->mu);
    while (s->count + ahead >= s->nslots && s->worker_rc == FC_OK) {
        pthread_cond_wait(&s->cv, &s->mu);
    }
    seq_slot *slot = s->worker_rc == FC_OK ? &s->slots[(s->head + ahead) % s->nslots] : NULL;
    pthread_mutex_unlock(&s->mu);
    return slot;
}

static void publish_slot(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    s->head = (s->head + 1) % s->nslots;
    s->count++;
    s->progress.measured++;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

/* Wait until the worker has stored everything queued; returns its error, if any. */
static fc_result drain(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    while (s->count > 0) {
        pthread_cond_wait(&s->cv, &s->mu);
    }
    const fc_result rc = s->worker_rc;
    pthread_mutex_unlock(&s->mu);
    return rc;
}

/* ---------------------------------------------------------------- moving and firing */

static fc_result gantry_fail(fc_sequencer *s, fc_result rc, const char *what)
{
    const fc_gantry_error *e = fc_gantry_last_error();
    return fc_fail(s->err, sizeof s->err, rc, "controller: %s: %s%s%s", what, fc_result_name(rc),
                   e->message[0] ? ": " : "", e->message);
}

static uint16_t take_move_id(fc_sequencer *s)
{
    const uint16_t id = s->next_move_id;
    s->next_move_id = id >= 0xFFFE ? 1 : (uint16_t)(id + 1);
    return id;
}

/* Start a MOVE to target (µm on axis_x, axis_y), optionally firing `count` pulses of `width_us` after settling. */
static fc_result move_start(fc_sequencer *s, const double target_mm[2], uint32_t width_us, uint16_t count,
                            uint16_t *move_id)
{
    const fc_seq_config *c = &s->cfg;
    fcp_move_msg_t m = {.move_id = take_move_id(s), .axis_mask = (uint8_t)((1u << c->axis_x) | (1u << c->axis_y))};
    m.target_um[c->axis_x] = (int32_t)llround(target_mm[0] * 1000.0);
    m.target_um[c->axis_y] = (int32_t)llround(target_mm[1] * 1000.0);
    if (count > 0) {
        m.flags = FCP_MOVE_FLAG_TRIGGER;
        m.trigger_width_us = width_us;
        m.trigger_count = count;
        m.trigger_interval_us = count > 1 ? width_us + c->readout_us : 0;
    }
    const fc_result rc = fc_gantry_move(c->gantry, &m, NULL);
    if (rc != FC_OK) {
        return gantry_fail(s, rc, "MOVE");
    }
    *move_id = m.move_id;
    return FC_OK;
}

/* Wait for the MOVE_DONE of `move_id`: the head is at its target, settled, and its trigger pulses have ended. */
static fc_result move_wait(fc_sequencer *s, uint16_t move_id)
{
    const fc_seq_config *c = &s->cfg;
    fcp_move_done_msg_t done;
    const fc_result rc = fc_gantry_wait_move(c->gantry, move_id, c->move_timeout_ms, &done);
    if (rc != FC_OK) {
        return gantry_fail(s, rc == FC_ERR_AGAIN ? FC_ERR_TIMEOUT : rc, "waiting for MOVE_DONE");
    }
    if (done.result != FCP_MOVE_REACHED) {
        return fc_fail(s->err, sizeof s->err, FC_ERR_DEVICE, "controller: move %u ended %s, not at its target", move_id,
                       done.result == FCP_MOVE_STOPPED ? "stopped (STOP)" : "aborted (fault or e-stop)");
    }
    s->here_mm[0] = done.position_um[c->axis_x] / 1000.0;
    s->here_mm[1] = done.position_um[c->axis_y] / 1000.0;
    return FC_OK;
}

/* Rejections are FC_ERR_AGAIN with the reason in why (the bracket is fired again); anything else ends the run. */
static fc_result reject(char *why, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static fc_result reject(char *why, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, len, fmt, ap);
    va_end(ap);
    return FC_ERR_AGAIN;
}

/* The device times of pulses 0..count-1 of move `move_id` from its TRIGGER_FIRED events. */
static fc_result collect_pulses(fc_sequencer *s, uint16_t move_id, uint32_t count, uint64_t *times, char *why,
                                size_t len)
{
    uint32_t seen = 0, got = 0;
    const int64_t deadline = fc_deadline_us(s->cfg.frame_timeout_ms);
    while (got < count) {
        fc_gantry_event ev;
        fc_result rc = fc_gantry_next_event(s->cfg.gantry, &ev, fc_ms_left(deadline));
        if (rc == FC_ERR_AGAIN) {
            return reject(why, len, "%u of %u TRIGGER_FIRED events of move %u arrived", got, count, move_id);
        }
        if (rc != FC_OK) {
            return gantry_fail(s, rc, "waiting for TRIGGER_FIRED");
        }
        if (ev.kind == FC_EVENT_LOST) {
            return reject(why, len, "%u controller event(s) were lost", ev.lost);
        }
        if (ev.kind == FC_EVENT_DISCONNECTED) {
            return fc_fail(s->err, sizeof s->err, FC_ERR_DISCONNECTED, "controller: disconnected during the bracket");
        }
        if (ev.kind != FC_EVENT_DEVICE) {
            continue;
        }
        if (ev.msg.id == FCP_MSG_FAULT) {
            return fc_fail(s->err, sizeof s->err, FC_ERR_DEVICE, "controller: FAULT %u during the bracket",
                           ev.msg.u.fault.fault);
        }
        const fcp_trigger_fired_msg_t *t = &ev.msg.u.trigger_fired;
        if (ev.msg.id != FCP_MSG_TRIGGER_FIRED || t->move_id != move_id) {
            continue;
        }
        if (t->index >= count || (seen & (1u << t->index))) {
            return reject(why, len, "pulse %u of move %u reported %s", t->index, move_id,
                          t->index >= count ? "beyond the bracket" : "twice");
        }
        seen |= 1u << t->index;
        times[t->index] = t->time_us;
        got++;
    }
    return FC_OK;
}

/* Host GPIO trigger with a strobe line: drop its queued edges (of a rejected bracket, or from before the run). */
static void flush_strobe(fc_sequencer *s)
{
    fc_gpio_edge e[16];
    size_t n = 0;
    while (s->has_strobe && fc_gpio_read_edges(s->cfg.gpio, 0, e, 16, &n) == FC_OK && n > 0) {
    }
}

/* Empty the camera of frames of a rejected bracket, the event queue of its events and the strobe of its edges. */
static void flush_stray(fc_sequencer *s)
{
    fc_camera_frame f;
    while (fc_camera_dequeue(s->cfg.camera, DRAIN_MS, &f) == FC_OK) {
        if (fc_camera_release(s->cfg.camera, &f) != FC_OK) {
            break; /* the next bracket's dequeue reports the camera's state */
        }
    }
    fc_gantry_event ev;
    while (fc_gantry_next_event(s->cfg.gantry, &ev, 0) == FC_OK) {
    }
    flush_strobe(s);
}

/* Frame k's exposure: the camera's report, or the pulse's width when it reports none (a free-running camera is not
 * told of the trigger; an end-of-frame timestamp is then taken back by the pulse's width, not by NaN). */
static double frame_exposure_us(const fc_sequencer *s, uint32_t k, const fc_camera_frame_info *in)
{
    return in->exposure_known && in->exposure_us > 0 ? in->exposure_us : s->exposures_us[k];
}

/* Controller trigger: how far frame k's start (its controller time) lies from its pulse's TRIGGER_FIRED edge, and
 * the tolerance; 0 if the frame has no controller time. */
static int frame_offset_controller(const fc_sequencer *s, const seq_slot *slot, uint32_t k,
                                   const fc_camera_frame_info *in, double *off_us, double *tol_us)
{
    const double edge_us =
        in->timestamp_eof ? (double)in->controller_us - frame_exposure_us(s, k, in) : (double)in->controller_us;
    *off_us = edge_us - (double)slot->trigger_us[k];
    *tol_us = s->cfg.match_tolerance_us + in->controller_bound_us;
    return in->controller_time_valid != 0;
}

/* Host GPIO trigger: how far frame k's start (its CLOCK_MONOTONIC timestamp) lies outside the interval that holds
 * its pulse's rising edge (the strobe's edge: one instant), and the tolerance. */
static int frame_offset_host(const fc_sequencer *s, const seq_slot *slot, uint32_t k, const fc_camera_frame_info *in,
                             double *off_us, double *tol_us)
{
    const double start_ns =
        in->timestamp_eof ? (double)in->timestamp_ns - frame_exposure_us(s, k, in) * 1e3 : (double)in->timestamp_ns;
    const double lo = (double)slot->edge_ns[k][0], hi = (double)slot->edge_ns[k][1];
    *off_us = (start_ns < lo ? start_ns - lo : start_ns > hi ? start_ns - hi : 0) * 1e-3;
    *tol_us = s->cfg.match_tolerance_us;
    return 1;
}

/* Take frame k of the bracket and check it against its pulse; copy its pixels into the slot. */
static fc_result take_frame(fc_sequencer *s, seq_slot *slot, uint32_t k, char *why, size_t len)
{
    const fc_seq_config *c = &s->cfg;
    fc_camera_frame f;
    fc_result rc = fc_camera_dequeue(c->camera, c->frame_timeout_ms, &f);
    if (rc == FC_ERR_TIMEOUT) {
        return reject(why, len, "frame %u of the bracket did not arrive within %d ms", k, c->frame_timeout_ms);
    }
    if (rc != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rc, "camera: %s", fc_camera_last_error(c->camera));
    }
    const fc_camera_frame_info *in = &f.info;
    double off_us = 0, tol_us = 0;
    const int timed = c->gpio ? frame_offset_host(s, slot, k, in, &off_us, &tol_us)
                              : frame_offset_controller(s, slot, k, in, &off_us, &tol_us);
    if (in->error) {
        rc = reject(why, len, "frame %llu is flagged corrupt", (unsigned long long)in->sequence);
    } else if (!timed) {
        rc = reject(why, len, "frame %llu has no controller time (clock sync)", (unsigned long long)in->sequence);
    } else if (!(fabs(off_us) <= tol_us)) { /* NaN fails too */
        rc = reject(why, len, "frame %llu is %.0f µs from the edge of pulse %u (tolerance %.0f µs)%s",
                    (unsigned long long)in->sequence, off_us, k, tol_us,
                    in->dropped_before ? ", frames were dropped before it" : "");
    } else if (k > 0 && (in->dropped_before > 0 || in->sequence != slot->sequence[k - 1] + 1)) {
        rc = reject(why, len, "frame %llu follows frame %llu with %u dropped", (unsigned long long)in->sequence,
                    (unsigned long long)slot->sequence[k - 1], in->dropped_before);
    } else if (c->trigger != FC_TRIGGER_FREE_RUN && (!in->exposure_known || !(in->exposure_us > 0))) {
        rc = fc_fail(s->err, sizeof s->err, FC_ERR_UNSUPPORTED, "camera: frames do not report their exposure");
    } else {
        uint16_t *dst = slot->raw + (size_t)k * s->pixels;
        for (uint32_t y = 0; y < s->height; y++) {
            const uint8_t *row = (const uint8_t *)f.data + (size_t)y * f.stride;
            if (f.sample == FC_SAMPLE_U16) {
                memcpy(dst + (size_t)y * s->width, row, (size_t)s->width * sizeof *dst);
            } else {
                for (uint32_t x = 0; x < s->width; x++) {
                    dst[(size_t)y * s->width + x] = row[x];
                }
            }
        }
        slot->exposure_us[k] = frame_exposure_us(s, k, in);
        slot->sequence[k] = in->sequence;
    }
    const fc_result rel = fc_camera_release(c->camera, &f);
    if (rc == FC_OK && rel != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rel, "camera: %s", fc_camera_last_error(c->camera));
    }
    return rc;
}

static fc_result set_exposure(fc_sequencer *s, double exposure_us);

/* Host GPIO trigger: the rising edge of the next strobe pulse, at most frame_timeout_ms after `fired_ns` (when the
 * host set the trigger line); falling edges are skipped. A rising edge from before is a stray: rejected. */
static fc_result strobe_edge(fc_sequencer *s, uint32_t k, int64_t fired_ns, int64_t *edge_ns, char *why, size_t len)
{
    const int64_t deadline = fc_deadline_us(s->cfg.frame_timeout_ms);
    for (;;) {
        fc_gpio_edge e;
        size_t n = 0;
        const fc_result rc = fc_gpio_read_edges(s->cfg.gpio, fc_ms_left(deadline), &e, 1, &n);
        if (rc != FC_OK) {
            return fc_fail(s->err, sizeof s->err, rc, "GPIO strobe line: reading its edges: %s", fc_result_message(rc));
        }
        if (n == 0) {
            if (fc_ms_left(deadline) > 0) {
                continue; /* woken without an edge */
            }
            return reject(why, len, "no strobe edge within %d ms of trigger pulse %u", s->cfg.frame_timeout_ms, k);
        }
        if (!e.rising) {
            continue;
        }
        if ((int64_t)e.timestamp_ns < fired_ns) {
            return reject(why, len, "a strobe edge %.0f µs before trigger pulse %u (a stray pulse)",
                          (double)(fired_ns - (int64_t)e.timestamp_ns) * 1e-3, k);
        }
        *edge_ns = (int64_t)e.timestamp_ns;
        return FC_OK;
    }
}

/* Host GPIO trigger, the head at p and settled: each exposure one fc_gpio_trigger_pulse of its width, its rising edge
 * timed by the strobe line or bracketed by the host's clock around the call, and its frame taken before the next
 * pulse (so a camera in EXTERNAL mode can be given the next exposure). FC_ERR_AGAIN: rejected. */
static fc_result fire_gpio(fc_sequencer *s, seq_slot *slot, char *why, size_t len)
{
    const fc_seq_config *c = &s->cfg;
    for (uint32_t k = 0; k < c->exposure_count; k++) {
        fc_result rc = set_exposure(s, s->exposures_us[k]);
        if (rc != FC_OK) {
            return rc;
        }
        const uint32_t width_us = (uint32_t)llround(s->exposures_us[k]);
        const int64_t before_ns = fc_mono_ns();
        if ((rc = fc_gpio_trigger_pulse(c->gpio, width_us)) != FC_OK) {
            return fc_fail(s->err, sizeof s->err, rc, "GPIO trigger line: pulse %u of %u µs: %s", k, width_us,
                           fc_result_message(rc));
        }
        /* the line went active after before_ns and at least width_us before the call returned */
        slot->edge_ns[k][0] = before_ns;
        slot->edge_ns[k][1] = fc_mono_ns() - (int64_t)width_us * 1000;
        slot->trigger_us[k] = 0;
        if (s->has_strobe) {
            if ((rc = strobe_edge(s, k, before_ns, &slot->edge_ns[k][0], why, len)) != FC_OK) {
                return rc;
            }
            slot->edge_ns[k][1] = slot->edge_ns[k][0];
        }
        if ((rc = take_frame(s, slot, k, why, len)) != FC_OK) {
            return rc;
        }
        slot->taken = k + 1;
    }
    return FC_OK;
}

/* EXTERNAL mode: the camera's exposure for the next pulse. Set only when it changes: a V4L2 camera discards the
 * frames in flight at a change (docs/camera.md). */
static fc_result set_exposure(fc_sequencer *s, double exposure_us)
{
    const fc_seq_config *c = &s->cfg;
    if (c->trigger != FC_TRIGGER_EXTERNAL || exposure_us == s->exposure_set_us) {
        return FC_OK;
    }
    const fc_result rc = fc_camera_set_exposure(c->camera, exposure_us);
    if (rc != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rc, "camera: %s", fc_camera_last_error(c->camera));
    }
    s->exposure_set_us = exposure_us;
    return FC_OK;
}

/* A started move to a position. */
typedef struct seq_move {
    uint16_t id;
} seq_move;

/* The move to p, firing the bracket's burst. One MOVE: the controller makes the one-sided approach itself
 * (CONFIGURE_AXIS backlash_um, configured by the caller), overshooting without settling; a separate MOVE to an
 * approach point would settle there too (settle_us), for no exposure. */
static fc_result first_move(fc_sequencer *s, const fc_seq_position *p, seq_move *mv)
{
    const fc_result rc = set_exposure(s, s->exposures_us[0]);
    if (rc != FC_OK) {
        return rc;
    }
    const uint16_t pulses = s->cfg.gpio ? 0 : s->equal_exposures ? (uint16_t)s->cfg.exposure_count : 1;
    return move_start(s, p->target_mm, (uint32_t)llround(s->exposures_us[0]), pulses, &mv->id);
}

/* Take the frames of the slot's bracket not taken yet and match them to their pulses. FC_ERR_AGAIN: rejected. */
static fc_result take_frames(fc_sequencer *s, seq_slot *slot, char *why, size_t len)
{
    for (uint32_t k = slot->taken; k < s->cfg.exposure_count; k++) {
        const fc_result rc = take_frame(s, slot, k, why, len);
        if (rc != FC_OK) {
            return rc;
        }
        slot->taken = k + 1;
    }
    return FC_OK;
}

/* Fire the slot's bracket, its move `mv` started: wait for it (MOVE_DONE comes after the burst's last pulse has
 * ended, so the exposure is over), collect the pulses' events. A burst's frames stay in the camera
 * (take_frames); the further exposures of an unequal bracket are one TRIGGER request each, sent after the previous
 * frame was taken, so their frames are all taken here. FC_ERR_AGAIN: rejected. */
static fc_result fire(fc_sequencer *s, seq_slot *slot, seq_move mv, char *why, size_t len)
{
    const fc_seq_config *c = &s->cfg;
    const uint32_t n = c->exposure_count;
    fc_result rc = move_wait(s, mv.id);
    if (rc != FC_OK) {
        return rc;
    }
    slot->move_id = mv.id;
    slot->head_mm[0] = s->here_mm[0];
    slot->head_mm[1] = s->here_mm[1];
    slot->taken = 0;
    if (c->gpio) {
        return fire_gpio(s, slot, why, len);
    }
    const uint32_t burst = s->equal_exposures ? n : 1;
    if ((rc = collect_pulses(s, slot->move_id, burst, slot->trigger_us, why, len)) != FC_OK || burst == n) {
        return rc;
    }
    for (uint32_t k = 0; k < n; k++) {
        if (k >= burst) { /* a further exposure: one TRIGGER request, after the previous frame arrived */
            if ((rc = set_exposure(s, s->exposures_us[k])) != FC_OK) {
                return rc;
            }
            if ((rc = fc_gantry_trigger(c->gantry, (uint32_t)llround(s->exposures_us[k]), 1, 0, NULL)) != FC_OK) {
                return gantry_fail(s, rc, "TRIGGER");
            }
            if ((rc = collect_pulses(s, FCP_MOVE_ID_NONE, 1, slot->trigger_us + k, why, len)) != FC_OK) {
                return rc;
            }
        }
        if ((rc = take_frame(s, slot, k, why, len)) != FC_OK) {
            return rc;
        }
        slot->taken = k + 1;
    }
    return FC_OK;
}

/* After the rejected bracket number `attempt` (0-based) of p: flush its strays and warn, or fail after the last. */
static fc_result rejected(fc_sequencer *s, const fc_seq_position *p, uint32_t attempt, const char *why)
{
    const fc_seq_config *c = &s->cfg;
    flush_stray(s);
    if (attempt >= c->retries) {
        return fc_fail(
            s->err, sizeof s->err, FC_ERR_IO,
            "position (%d, %d) pass %u: frames and trigger pulses did not match in %u brackets; the last: %s", p->m,
            p->n, p->pass, attempt + 1, why);
    }
    warn(s, "position (%d, %d) pass %u: %s; bracket fired again (attempt %u of %u)", p->m, p->n, p->pass, why,
         attempt + 2, c->retries + 1);
    pthread_mutex_lock(&s->mu);
    s->progress.retries++;
    pthread_mutex_unlock(&s->mu);
    return FC_OK;
}

/* Fire the slot's bracket until it is accepted (bounded), `started` its first move if already under way. With
 * `defer` a burst's frames are left for take_frames (matched while the next move runs); otherwise all are taken. */
static fc_result measure_at(fc_sequencer *s, seq_slot *slot, const seq_move *started, int defer)
{
    const fc_seq_position *p = &s->positions[slot->index];
    for (uint32_t attempt = slot->attempts;; attempt++) {
        char why[200] = "";
        seq_move mv;
        fc_result rc = started ? FC_OK : first_move(s, p, &mv);
        if (started) {
            mv = *started;
            started = NULL;
        }
        if (rc == FC_OK) {
            rc = fire(s, slot, mv, why, sizeof why);
        }
        if (rc == FC_OK && !defer) {
            rc = take_frames(s, slot, why, sizeof why);
        }
        if (rc != FC_ERR_AGAIN) {
            slot->attempts = attempt + 1;
            return rc;
        }
        if ((rc = rejected(s, p, attempt, why)) != FC_OK) {
            return rc;
        }
    }
}

/* A position whose frames all matched: link warnings, then to the worker, then the progress callback. */
static void queue_measured(fc_sequencer *s, seq_slot *slot)
{
    const fc_seq_config *c = &s->cfg;
    const fc_seq_position *p = &s->positions[slot->index];
    fc_gantry_stats st;
    fc_gantry_get_stats(c->gantry, &st);
    if (st.retransmissions > s->link.retransmissions || st.events_lost > s->link.events_lost) {
        warn(s, "position (%d, %d) pass %u: controller link retransmissions +%llu, events lost +%llu", p->m, p->n,
             p->pass, (unsigned long long)(st.retransmissions - s->link.retransmissions),
             (unsigned long long)(st.events_lost - s->link.events_lost));
    }
    s->link = st;
    const size_t index = slot->index;
    publish_slot(s);
    if (c->measured) {
        pthread_mutex_lock(&s->mu);
        const size_t written = s->progress.written;
        pthread_mutex_unlock(&s->mu);
        c->measured(c->measured_user, index, written);
    }
}

/* Take and match the frames of the pending position (its bracket fired; `mv`, if not NULL, the next position's
 * first move, running meanwhile) and queue it. A rejected bracket is fired again at its own position: wait for the
 * running move, go back (one-sided) and measure it there; *moved_back then says the head left the next move's
 * target. */
static fc_result complete_pending(fc_sequencer *s, seq_slot **pending, const seq_move *mv, int *moved_back)
{
    seq_slot *slot = *pending;
    if (!slot) {
        return FC_OK;
    }
    char why[200] = "";
    fc_result rc = take_frames(s, slot, why, sizeof why);
    if (rc == FC_ERR_AGAIN) {
        if (mv && (rc = move_wait(s, mv->id)) != FC_OK) {
            return rc;
        }
        if ((rc = rejected(s, &s->positions[slot->index], slot->attempts - 1, why)) == FC_OK) {
            rc = measure_at(s, slot, NULL, 0);
        }
        if (moved_back) {
            *moved_back = 1;
        }
    }
    if (rc != FC_OK) {
        return rc;
    }
    queue_measured(s, slot);
    *pending = NULL;
    return FC_OK;
}

/* Measure position `index`: its first move starts, the pending position's frames are matched while it runs, then
 * its bracket is fired; a burst's frames become the new pending position, others are queued at once. */
static fc_result measure(fc_sequencer *s, size_t index, seq_slot **pending)
{
    const fc_seq_position *p = &s->positions[index];
    seq_slot *slot = claim_slot(s, *pending ? 1 : 0);
    if (!slot) {
        return FC_ERR_STATE; /* the worker failed: its error is reported */
    }
    slot->index = index;
    slot->attempts = 0;
    seq_move mv;
    fc_result rc = first_move(s, p, &mv);
    if (rc == FC_OK && *pending) {
        int moved_back = 0;
        rc = complete_pending(s, pending, &mv, &moved_back);
        if (rc == FC_OK && moved_back) {
            rc = first_move(s, p, &mv); /* from where the retry left the head */
        }
    }
    if (rc == FC_OK) {
        rc = measure_at(s, slot, &mv, 1);
    }
    if (rc != FC_OK) {
        return rc;
    }
    if (slot->taken == s->cfg.exposure_count) {
        queue_measured(s, slot);
    } else {
        *pending = slot;
    }
    return FC_OK;
}

/* Before the first position of a pass: everything of the last film written, then the film changed. */
static fc_result change_pass(fc_sequencer *s, uint32_t pass)
{
    const fc_seq_config *c = &s->cfg;
    fc_result rc = drain(s);
    if (rc != FC_OK) {
        return FC_ERR_STATE;
    }
    if (c->slide_output >= 0) {
        const uint8_t bit = (uint8_t)(1u << c->slide_output);
        if ((rc = fc_gantry_set_aux(c->gantry, bit, pass % 2 ? bit : 0, NULL)) != FC_OK) {
            return gantry_fail(s, rc, "SET_AUX (filter slide)");
        }
    }
    if (c->change_pass) {
        char err[FC_SEQ_MSG_MAX] = "";
        if ((rc = c->change_pass(c->pass_user, pass, err, sizeof err)) != FC_OK) {
            return fc_fail(s->err, sizeof s->err, rc, "film change to pass %u: %s", pass,
                           err[0] ? err : fc_result_message(rc));
        }
    }
    return FC_OK;
}

/* Whether a pause or an abort was asked for. */
static int hold_requested(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    const int asked = s->paused || s->aborted;
    pthread_mutex_unlock(&s->mu);
    return asked;
}

/* Hold while paused; 1 if the run must stop (abort). */
static int hold(fc_sequencer *s)
{
    pthread_mutex_lock(&s->mu);
    if (s->paused && !s->aborted) {
        s->progress.state = FC_SEQ_PAUSED;
        pthread_cond_broadcast(&s->cv);
        while (s->paused && !s->aborted) {
            pthread_cond_wait(&s->cv, &s->mu);
        }
        s->progress.state = FC_SEQ_RUNNING;
    }
    const int stop = s->aborted;
    pthread_mutex_unlock(&s->mu);
    return stop;
}

/* Camera set up to follow the controller's trigger, with a format the merge takes. */
static fc_result camera_setup(fc_sequencer *s)
{
    const fc_seq_config *c = &s->cfg;
    fc_result rc = fc_camera_attach_controller(c->camera, c->gantry);
    fc_camera_config cc, applied;
    fc_camera_config_init(&cc);
    cc.trigger = c->trigger;
    cc.buffers = c->camera_buffers;
    cc.exposure_us = c->trigger == FC_TRIGGER_FREE_RUN ? 0 : s->exposures_us[0]; /* free run: the pulse is it */
    if (rc == FC_OK) {
        rc = fc_camera_configure(c->camera, &cc, &applied);
    }
    fc_camera_format fmt;
    uint32_t w = 0, h = 0;
    if (rc == FC_OK) {
        rc = fc_camera_current_format(c->camera, &fmt, &w, &h);
    }
    if (rc != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rc, "camera: %s", fc_camera_last_error(c->camera));
    }
    if (fmt.sample != FC_SAMPLE_U16 && fmt.sample != FC_SAMPLE_U8) {
        return fc_fail(s->err, sizeof s->err, FC_ERR_UNSUPPORTED,
                       "camera: format %s delivers no raw samples (8 or 16 bit); the scan merges raw brackets — "
                       "choose a raw format (for sim: output=raw)",
                       fmt.name);
    }
    if (w != c->calibration->width || h != c->calibration->height) {
        return fc_fail(s->err, sizeof s->err, FC_ERR_INVALID_ARGUMENT,
                       "camera: frames of %ux%u but the calibration '%s' is for %ux%u", w, h, c->calibration->id,
                       c->calibration->width, c->calibration->height);
    }
    s->exposure_set_us = cc.exposure_us;
    s->width = w;
    s->height = h;
    s->pixels = (size_t)w * h;
    if ((rc = fc_camera_start(c->camera)) != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rc, "camera: %s", fc_camera_last_error(c->camera));
    }
    return FC_OK;
}

/* Host GPIO trigger: the trigger line idle (which checks that the handle has one), the strobe line found (its
 * stale edges dropped). */
static fc_result gpio_setup(fc_sequencer *s)
{
    fc_gpio *g = s->cfg.gpio;
    if (!g) {
        return FC_OK;
    }
    fc_result rc = fc_gpio_set(g, FC_GPIO_TRIGGER, 0);
    if (rc != FC_OK) {
        return fc_fail(s->err, sizeof s->err, rc == FC_ERR_STATE ? FC_ERR_INVALID_ARGUMENT : rc,
                       "sequencer: the GPIO handle %s",
                       rc == FC_ERR_STATE ? "has no trigger line (TRIGGER role)" : "cannot set its trigger line idle");
    }
    fc_gpio_edge e;
    size_t n = 0;
    rc = fc_gpio_read_edges(g, 0, &e, 1, &n);
    s->has_strobe = rc == FC_OK;
    if (rc != FC_OK && rc != FC_ERR_STATE) {
        return fc_fail(s->err, sizeof s->err, rc, "GPIO strobe line: reading its edges: %s", fc_result_message(rc));
    }
    flush_strobe(s);
    return FC_OK;
}

static fc_result alloc_slots(fc_sequencer *s)
{
    const fc_seq_config *c = &s->cfg;
    const uint32_t nslots = c->queue_depth + 1; /* and the position whose frames are matched during the next move */
    s->slots = calloc(nslots, sizeof *s->slots);
    if (!s->slots) {
        return fc_fail(s->err, sizeof s->err, FC_ERR_NO_MEMORY, "sequencer: out of memory");
    }
    s->nslots = nslots;
    for (uint32_t i = 0; i < s->nslots; i++) {
        seq_slot *slot = &s->slots[i];
        slot->raw = malloc(s->pixels * c->exposure_count * sizeof *slot->raw);
        slot->irradiance = malloc(s->pixels * sizeof *slot->irradiance);
        slot->variance = malloc(s->pixels * sizeof *slot->variance);
        if (!slot->raw || !slot->irradiance || !slot->variance) {
            return fc_fail(s->err, sizeof s->err, FC_ERR_NO_MEMORY,
                           "sequencer: out of memory for %u positions of %u frames of %ux%u", s->nslots,
                           c->exposure_count, s->width, s->height);
        }
    }
    return FC_OK;
}

static fc_result measure_all(fc_sequencer *s)
{
    const fc_seq_config *c = &s->cfg;
    fcp_status_rsp_msg_t st;
    fc_result rc = fc_gantry_get_status(c->gantry, &st);
    if (rc != FC_OK) {
        return gantry_fail(s, rc, "GET_STATUS");
    }
    s->here_mm[0] = st.position_um[c->axis_x] / 1000.0;
    s->here_mm[1] = st.position_um[c->axis_y] / 1000.0;
    fc_gantry_get_stats(c->gantry, &s->link);
    int64_t pass = -1;
    seq_slot *pending = NULL; /* the last position: its bracket fired, its frames not yet matched */
    for (size_t i = 0; i < c->position_count; i++) {
        const fc_seq_position *p = &s->positions[i];
        /* a pause, an abort or a film change comes after the current position is complete */
        if ((hold_requested(s) || (int64_t)p->pass != pass) &&
            (rc = complete_pending(s, &pending, NULL, NULL)) != FC_OK) {
            return rc;
        }
        if (hold(s)) {
            rc = complete_pending(s, &pending, NULL, NULL);
            return rc != FC_OK ? rc : FC_ERR_INTERRUPTED;
        }
        if ((int64_t)p->pass != pass) {
            if ((rc = change_pass(s, p->pass)) != FC_OK) {
                return rc;
            }
            pass = p->pass;
        }
        if ((rc = measure(s, i, &pending)) != FC_OK) {
            return rc;
        }
    }
    return complete_pending(s, &pending, NULL, NULL);
}

fc_result fc_seq_run(fc_sequencer *s)
{
    if (!s) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (s->ran) {
        return fc_fail(s->err, sizeof s->err, FC_ERR_STATE, "sequencer: fc_seq_run runs once per sequencer");
    }
    s->ran = 1;
    s->err[0] = '\0';
    const fc_seq_config *c = &s->cfg;
    fc_gantry_event ev;
    while (fc_gantry_next_event(c->gantry, &ev, 0) == FC_OK) {
        /* events from before the run belong to no bracket */
    }
    set_state(s, FC_SEQ_RUNNING);
    fc_result rc = gpio_setup(s);
    if (rc == FC_OK) {
        rc = camera_setup(s);
    }
    pthread_t worker;
    int worker_running = 0;
    if (rc == FC_OK && (rc = alloc_slots(s)) == FC_OK) {
        if (pthread_create(&worker, NULL, worker_main, s) != 0) {
            rc = fc_fail(s->err, sizeof s->err, FC_ERR_THREAD, "sequencer: cannot start the worker thread");
        } else {
            worker_running = 1;
            rc = measure_all(s);
        }
    }
    set_state(s, FC_SEQ_DRAINING);
    if (worker_running) {
        const fc_result wrc = drain(s); /* an abort lets every measured position be written */
        pthread_mutex_lock(&s->mu);
        s->worker_stop = 1;
        pthread_cond_broadcast(&s->cv);
        pthread_mutex_unlock(&s->mu);
        pthread_join(worker, NULL);
        if (wrc != FC_OK) { /* the writer's failure is the cause of whatever the loop saw after it */
            rc = wrc;
            snprintf(s->err, sizeof s->err, "%s", s->worker_err);
        }
    }
    const fc_result stop_rc = fc_camera_stop(c->camera);
    const fc_result detach_rc = fc_camera_attach_controller(c->camera, NULL);
    if (rc == FC_OK && (stop_rc != FC_OK || detach_rc != FC_OK)) {
        rc = fc_fail(s->err, sizeof s->err, stop_rc != FC_OK ? stop_rc : detach_rc, "camera: %s",
                     fc_camera_last_error(c->camera));
    }
    if (rc == FC_ERR_INTERRUPTED) {
        snprintf(s->err, sizeof s->err, "aborted after %zu of %zu positions; every one of them is written",
                 s->progress.written, s->progress.total);
    }
    set_state(s, FC_SEQ_DONE);
    return rc;
}
