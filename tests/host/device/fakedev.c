/* SPDX-License-Identifier: MIT */
/* Loopback transport + minimal device built on the protocol codec's server (duplicate cache included). */
#define _POSIX_C_SOURCE 200809L
#include "fakedev.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/monotime.h"
#include "fcproto/fcproto.h"
#include "transport/transport_impl.h"

enum { RX_SLOTS = 256 };

struct fakedev {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    fakedev_cfg cfg;
    fcp_server_t srv;
    uint32_t rng;
    int plugged, woken, generation, seen_generation;
    uint8_t outputs, state;
    uint64_t triggers, aux, dropped;
    int stall_id; /* message id whose next write is stalled, -1 for none */
    uint32_t stall_ms;
    struct {
        size_t len;
        uint8_t data[FCP_MAX_FRAME];
    } rx[RX_SLOTS];
    size_t rx_head, rx_count;
};

typedef struct fake_t {
    fc_transport base;
    fakedev *d;
} fake_t;

static double rnd(fakedev *d)
{
    d->rng = d->rng * 1664525u + 1013904223u;
    return (d->rng >> 8) / 16777216.0;
}

/* Queue a device->host transfer, subject to the IN link faults; mu held. */
static void to_host(fakedev *d, const uint8_t *frame, size_t len)
{
    if (rnd(d) < d->cfg.drop_in) {
        d->dropped++;
        return;
    }
    if (d->rx_count == RX_SLOTS) {
        return;
    }
    size_t i = (d->rx_head + d->rx_count++) % RX_SLOTS;
    memcpy(d->rx[i].data, frame, len);
    d->rx[i].len = len;
    if (rnd(d) < d->cfg.corrupt_in) {
        d->rx[i].data[(size_t)(rnd(d) * (double)len)] ^= (uint8_t)(1u << (int)(rnd(d) * 8));
    }
    pthread_cond_broadcast(&d->cv);
}

static uint64_t dev_now(fakedev *d)
{
    return (uint64_t)(fc_mono_us() + d->cfg.clock_offset_us);
}

static void emit(fakedev *d, fcp_msg_t *ev)
{
    uint8_t out[FCP_MAX_FRAME];
    size_t len;
    if (fcp_server_event(&d->srv, ev, out, sizeof out, &len) == FCP_ERR_OK) {
        to_host(d, out, len);
    }
}

static fcp_err_t handle(void *ctx, const fcp_msg_t *req, fcp_msg_t *rsp, fcp_diag_t *diag)
{
    fakedev *d = ctx;
    switch (req->id) {
    case FCP_MSG_IDENTIFY:
        rsp->u.identify_rsp =
            (fcp_identify_rsp_msg_t){.proto_major = d->cfg.proto_major,
                                     .proto_minor = 0,
                                     .fw_major = 0,
                                     .fw_minor = 1,
                                     .axis_count = 3,
                                     .queue_capacity = 8,
                                     .capabilities = FCP_CAP_CAMERA_TRIGGER | FCP_CAP_AUX_OUTPUTS | FCP_CAP_SIMULATED,
                                     .board_uid = {1, 2, 3},
                                     .board_type = FCP_BOARD_SIMULATOR};
        return FCP_ERR_OK;
    case FCP_MSG_GET_STATUS:
        rsp->u.status_rsp = (fcp_status_rsp_msg_t){
            .state = d->state, .outputs = d->outputs, .current_move_id = FCP_MOVE_ID_NONE, .time_us = dev_now(d)};
        return FCP_ERR_OK;
    case FCP_MSG_CLOCK_QUERY:
        rsp->u.clock.time_us = dev_now(d);
        return FCP_ERR_OK;
    case FCP_MSG_HEARTBEAT:
        return FCP_ERR_OK;
    case FCP_MSG_GET_AUX:
    case FCP_MSG_SET_AUX:
        if (req->id == FCP_MSG_SET_AUX) {
            d->aux++;
            d->outputs = (uint8_t)((d->outputs & ~req->u.set_aux.mask) | (req->u.set_aux.value & req->u.set_aux.mask));
        }
        rsp->u.aux_state = (fcp_aux_state_msg_t){.outputs = d->outputs, .inputs = 0};
        return FCP_ERR_OK;
    case FCP_MSG_TRIGGER:
        d->triggers++;
        for (uint16_t i = 0; i < req->u.trigger.count; i++) {
            fcp_msg_t ev;
            fcp_msg_init(&ev, FCP_MSG_TRIGGER_FIRED, 0);
            ev.u.trigger_fired = (fcp_trigger_fired_msg_t){
                .move_id = FCP_MOVE_ID_NONE, .index = i, .count = req->u.trigger.count, .time_us = dev_now(d)};
            emit(d, &ev);
        }
        return FCP_ERR_OK;
    default:
        return FCP_ERR_NOT_SUPPORTED;
    }
}

static void status(void *ctx, fcp_server_status_t *st)
{
    fakedev *d = ctx;
    *st = (fcp_server_status_t){.state = d->state, .queue_depth = 0, .queue_free = 8};
}

static int live(fakedev *d, fake_t *f)
{
    (void)f;
    return d->plugged && d->seen_generation == d->generation;
}

static int fake_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    fakedev *d = ((fake_t *)t)->d;
    pthread_mutex_lock(&d->mu);
    if (d->stall_id >= 0 && len > 4 && data[4] == d->stall_id) { /* byte 4 of a frame is its message id */
        struct timespec pause = {(time_t)(d->stall_ms / 1000u), (long)(d->stall_ms % 1000u) * 1000000L};
        d->stall_id = -1;
        pthread_mutex_unlock(&d->mu);
        nanosleep(&pause, NULL);
        pthread_mutex_lock(&d->mu);
    }
    int rc = FC_OK;
    if (!live(d, (fake_t *)t)) {
        rc = FC_ERR_DISCONNECTED;
    } else if (rnd(d) < d->cfg.drop_out) {
        d->dropped++;
    } else {
        uint8_t buf[FCP_MAX_FRAME];
        size_t n = len < sizeof buf ? len : sizeof buf;
        memcpy(buf, data, n);
        if (rnd(d) < d->cfg.corrupt_out) {
            buf[(size_t)(rnd(d) * (double)n)] ^= (uint8_t)(1u << (int)(rnd(d) * 8));
        }
        fcp_frame_t f;
        if (fcp_frame_decode(buf, n, &f, NULL) == FCP_ERR_OK) {
            uint8_t out[FCP_MAX_FRAME];
            size_t olen = 0;
            fcp_server_process(&d->srv, &f, out, sizeof out, &olen);
            if (olen) {
                to_host(d, out, olen);
            }
        }
    }
    pthread_mutex_unlock(&d->mu);
    return rc;
}

static int fake_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    fakedev *d = ((fake_t *)t)->d;
    int64_t deadline = fc_deadline_us(timeout_ms);
    int rc = FC_ERR_AGAIN;
    pthread_mutex_lock(&d->mu);
    for (;;) {
        if (!live(d, (fake_t *)t)) {
            rc = FC_ERR_DISCONNECTED;
            break;
        }
        if (d->rx_count) {
            size_t i = d->rx_head;
            d->rx_head = (d->rx_head + 1) % RX_SLOTS;
            d->rx_count--;
            *got = d->rx[i].len < cap ? d->rx[i].len : cap;
            memcpy(buf, d->rx[i].data, *got);
            rc = FC_OK;
            break;
        }
        if (d->woken) {
            d->woken = 0;
            rc = FC_ERR_INTERRUPTED;
            break;
        }
        if (fc_cond_wait_until(&d->cv, &d->mu, deadline) == ETIMEDOUT) {
            break;
        }
    }
    pthread_mutex_unlock(&d->mu);
    return rc;
}

static int fake_reopen(fc_transport *t, int timeout_ms)
{
    fakedev *d = ((fake_t *)t)->d;
    int64_t deadline = fc_deadline_us(timeout_ms);
    int rc = FC_ERR_NO_DEVICE;
    pthread_mutex_lock(&d->mu);
    while (!d->plugged && !d->woken && fc_cond_wait_until(&d->cv, &d->mu, deadline) != ETIMEDOUT) {
    }
    if (d->woken) {
        d->woken = 0;
        rc = FC_ERR_INTERRUPTED;
    } else if (d->plugged) {
        d->seen_generation = d->generation;
        d->rx_count = 0;
        rc = FC_OK;
    }
    pthread_mutex_unlock(&d->mu);
    return rc;
}

static void fake_wake(fc_transport *t)
{
    fakedev *d = ((fake_t *)t)->d;
    pthread_mutex_lock(&d->mu);
    d->woken = 1;
    pthread_cond_broadcast(&d->cv);
    pthread_mutex_unlock(&d->mu);
}

static int fake_connected(const fc_transport *t)
{
    fakedev *d = ((const fake_t *)t)->d;
    pthread_mutex_lock(&d->mu);
    int c = live(d, NULL);
    pthread_mutex_unlock(&d->mu);
    return c;
}

static void fake_destroy(fc_transport *t)
{
    free(t);
}

static const fc_transport_ops fake_ops = {
    .write = fake_write,
    .read = fake_read,
    .control = NULL,
    .reopen = fake_reopen,
    .wake = fake_wake,
    .connected = fake_connected,
    .destroy = fake_destroy,
};

fakedev *fakedev_create(const fakedev_cfg *cfg, fc_transport **t)
{
    fakedev *d = calloc(1, sizeof *d);
    fake_t *f = calloc(1, sizeof *f);
    if (!d || !f) {
        free(d);
        free(f);
        return NULL;
    }
    pthread_mutex_init(&d->mu, NULL);
    fc_cond_init_mono(&d->cv);
    d->cfg = *cfg;
    d->rng = cfg->seed ? cfg->seed : 1;
    d->plugged = 1;
    d->stall_id = -1;
    d->state = FCP_STATE_UNHOMED;
    fcp_server_init(&d->srv, handle, status, d);
    f->base.ops = &fake_ops;
    f->base.kind = FC_TRANSPORT_SIM;
    f->d = d;
    snprintf(f->base.serial, sizeof f->base.serial, "FAKE0001");
    snprintf(f->base.describe, sizeof f->base.describe, "fake loopback device");
    *t = &f->base;
    return d;
}

void fakedev_destroy(fakedev *d)
{
    pthread_cond_destroy(&d->cv);
    pthread_mutex_destroy(&d->mu);
    free(d);
}

#define GETTER(name, field)                                                                                            \
    uint64_t name(fakedev *d)                                                                                          \
    {                                                                                                                  \
        pthread_mutex_lock(&d->mu);                                                                                    \
        uint64_t v = d->field;                                                                                         \
        pthread_mutex_unlock(&d->mu);                                                                                  \
        return v;                                                                                                      \
    }
GETTER(fakedev_triggers_executed, triggers)
GETTER(fakedev_aux_executed, aux)
GETTER(fakedev_frames_dropped, dropped)

void fakedev_set_plugged(fakedev *d, int plugged)
{
    pthread_mutex_lock(&d->mu);
    d->plugged = plugged;
    if (!plugged) {
        d->generation++; /* a replug is a new enumeration: the old connection stays dead */
    }
    pthread_cond_broadcast(&d->cv);
    pthread_mutex_unlock(&d->mu);
}

void fakedev_stall_next_write(fakedev *d, uint8_t msg_id, uint32_t stall_ms)
{
    pthread_mutex_lock(&d->mu);
    d->stall_id = msg_id;
    d->stall_ms = stall_ms;
    pthread_mutex_unlock(&d->mu);
}
