/* tdev.c — device under test + minimal host for the firmware tests (see tdev.h).
 * SPDX-License-Identifier: MIT */
#include "tdev.h"

#include <stdlib.h>
#include <string.h>

struct tdev *tdev_new(unsigned axes, uint32_t hz, size_t log_cap)
{
    struct tdev *d = calloc(1, sizeof *d);
    if (d == NULL) {
        abort();
    }
    struct thal_step *log = log_cap ? calloc(log_cap, sizeof *log) : NULL;
    thal_init(&d->hal, axes, hz, log, log_cap);
    fcp_stream_init(&d->rx);
    d->seq = 1;
    if (thal_boot(&d->hal, &d->core) != FW_CORE_INIT_OK) {
        abort();
    }
    return d;
}

void tdev_free(struct tdev *d)
{
    if (d != NULL) {
        free(d->hal.log);
        free(d);
    }
}

int tdev_reboot(struct tdev *d)
{
    fcp_stream_init(&d->rx);
    d->hal.host_len = 0;
    d->n_ev = 0;
    d->have_rsp = false;
    return thal_boot(&d->hal, &d->core);
}

void tdev_collect(struct tdev *d)
{
    size_t off = 0;
    struct thal *t = &d->hal;
    for (;;) { /* until AGAIN: frames may remain in the decoder after the input is used up */
        size_t used = 0;
        fcp_frame_t f;
        fcp_err_t e = fcp_stream_feed(&d->rx, t->host + off, t->host_len - off, &used, &f);
        off += used;
        if (e == FCP_ERR_AGAIN) {
            break;
        }
        fcp_msg_t m;
        if (e != FCP_ERR_OK || fcp_msg_from_frame(&f, &m, NULL) != FCP_ERR_OK) {
            d->bad_frames++;
            continue;
        }
        const fcp_msg_info_t *mi = fcp_msg_info(m.id);
        if (mi->dir == FCP_DIR_EVENT) {
            if (d->n_ev < TDEV_EVENTS) {
                d->ev[d->n_ev++] = m;
            }
        } else {
            d->rsp = m;
            d->have_rsp = true;
        }
    }
    t->host_len = 0;
}

void tdev_send_raw(struct tdev *d, const uint8_t *data, size_t n)
{
    thal_send(&d->hal, data, n);
    thal_run(&d->hal, d->hal.poll_ticks);
    tdev_collect(d);
}

/* Send an encoded request up to `tries` times, `wait` polls apart; returns the response id or 0. */
static uint8_t send_and_wait(struct tdev *d, const uint8_t *frame, size_t len, uint16_t seq, int tries, int wait,
                             fcp_msg_t *rsp)
{
    d->have_rsp = false;
    for (int t = 0; t < tries; t++) {
        thal_send(&d->hal, frame, len);
        for (int i = 0; i < wait && !(d->have_rsp && d->rsp.seq == seq); i++) {
            thal_run(&d->hal, d->hal.poll_ticks);
            tdev_collect(d);
        }
        if (d->have_rsp && d->rsp.seq == seq) {
            if (rsp != NULL) {
                *rsp = d->rsp;
            }
            return d->rsp.id;
        }
    }
    return 0;
}

static size_t encode(struct tdev *d, fcp_msg_t *req, uint8_t *frame)
{
    size_t len;
    req->seq = d->seq++;
    if (fcp_msg_encode(req, frame, FCP_MAX_FRAME, &len, NULL) != FCP_ERR_OK) {
        abort(); /* tests only build valid requests here */
    }
    return len;
}

uint8_t tdev_request(struct tdev *d, fcp_msg_t *req, fcp_msg_t *rsp)
{
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = encode(d, req, frame);
    return send_and_wait(d, frame, len, req->seq, 1, 50000, rsp);
}

uint8_t tdev_request_retry(struct tdev *d, fcp_msg_t *req, fcp_msg_t *rsp)
{
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = encode(d, req, frame);
    uint64_t polls = d->hal.poll_ticks ? thal_us(&d->hal, 70000) / d->hal.poll_ticks : 1;
    return send_and_wait(d, frame, len, req->seq, 4, (int)polls, rsp);
}

size_t tdev_count(const struct tdev *d, uint8_t id)
{
    size_t n = 0;
    for (size_t i = 0; i < d->n_ev; i++) {
        n += (id == 0 || d->ev[i].id == id);
    }
    return n;
}

const fcp_msg_t *tdev_event(const struct tdev *d, uint8_t id, size_t k)
{
    for (size_t i = 0; i < d->n_ev; i++) {
        if (d->ev[i].id == id && k-- == 0) {
            return &d->ev[i];
        }
    }
    return NULL;
}

void tdev_clear_events(struct tdev *d)
{
    d->n_ev = 0;
}

bool tdev_run_idle(struct tdev *d, uint64_t us)
{
    bool idle = thal_run_idle(&d->hal, thal_us(&d->hal, us));
    tdev_collect(d);
    return idle;
}

void tdev_run(struct tdev *d, uint64_t us)
{
    thal_run(&d->hal, thal_us(&d->hal, us));
    tdev_collect(d);
}

void tdev_axis_defaults(fcp_configure_axis_msg_t *m, uint8_t axis)
{
    memset(m, 0, sizeof *m);
    m->axis = axis;
    m->flags = 0;
    m->steps_per_mm_milli = 80000;
    m->travel_min_um = 0;
    m->travel_max_um = 300000;
    m->max_velocity_um_s = 100000;
    m->max_accel_um_s2 = 1000000;
    m->home_fast_um_s = 20000;
    m->home_slow_um_s = 2000;
    m->home_backoff_um = 2000;
    m->home_position_um = 0;
    m->backlash_um = 0;
    m->settle_us = 0;
}

uint8_t tdev_configure(struct tdev *d, uint8_t axis, const fcp_configure_axis_msg_t *m)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CONFIGURE_AXIS, 0);
    if (m != NULL) {
        req.u.configure_axis = *m;
    } else {
        tdev_axis_defaults(&req.u.configure_axis, axis);
    }
    req.u.configure_axis.axis = axis;
    return tdev_request(d, &req, NULL);
}

uint8_t tdev_home(struct tdev *d, uint8_t mask)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_HOME, 0);
    req.u.home.axis_mask = mask;
    return tdev_request(d, &req, NULL);
}

uint8_t tdev_move(struct tdev *d, uint16_t id, uint8_t mask, const int32_t target_um[4])
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_MOVE, 0);
    req.u.move.move_id = id;
    req.u.move.axis_mask = mask;
    for (unsigned a = 0; a < 4; a++) {
        req.u.move.target_um[a] = target_um[a];
    }
    return tdev_request(d, &req, NULL);
}

uint8_t tdev_simple(struct tdev *d, uint8_t id)
{
    fcp_msg_t req;
    fcp_msg_init(&req, id, 0);
    return tdev_request(d, &req, NULL);
}

void tdev_status(struct tdev *d, fcp_status_rsp_msg_t *st)
{
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_GET_STATUS, 0);
    memset(st, 0, sizeof *st);
    if (tdev_request(d, &req, &rsp) == FCP_MSG_STATUS_RSP) {
        *st = rsp.u.status_rsp;
    }
}
