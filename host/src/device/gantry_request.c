/* SPDX-License-Identifier: MIT */
/* The request path: sequence numbers and slots from the protocol client, transmission, waiting for the match. */
#define _GNU_SOURCE
#include <stdio.h>
#include <string.h>
#include <sys/random.h>

#include "common/monotime.h"
#include "device/gantry_internal.h"

static _Thread_local fc_gantry_error tl_err;

const fc_gantry_error *fc_gantry_last_error(void)
{
    return &tl_err;
}

int gantry_fail(int rc, const fcp_msg_t *er, const char *msg)
{
    memset(&tl_err, 0, sizeof tl_err);
    tl_err.rc = rc;
    tl_err.field = FCP_NONE_U8;
    if (er && er->id == FCP_MSG_ERROR) {
        tl_err.request_id = er->u.error.request_id;
        tl_err.state = er->u.error.state;
        tl_err.field = er->u.error.field;
        tl_err.detail = er->u.error.detail;
    }
    if (msg) {
        snprintf(tl_err.message, sizeof tl_err.message, "%s", msg);
    } else if (er && er->id == FCP_MSG_ERROR) {
        const fcp_msg_info_t *ri = fcp_msg_info(tl_err.request_id);
        const fcp_msg_info_t *fi = ri;
        const char *field = ri && tl_err.field < ri->field_count ? fi->fields[tl_err.field].name : NULL;
        snprintf(tl_err.message, sizeof tl_err.message, "%s refused %s: %s (state %s%s%s, detail %ld)", "controller",
                 ri ? ri->name : "request", fcp_err_meaning((fcp_err_t)rc), fcp_state_name((fcp_state_t)tl_err.state),
                 field ? ", field " : "", field ? field : "", (long)tl_err.detail);
    } else {
        snprintf(tl_err.message, sizeof tl_err.message, "%s", fc_result_message(rc));
    }
    return rc;
}

uint16_t gantry_random_seq(void)
{
    uint16_t v;
    if (getrandom(&v, sizeof v, GRND_NONBLOCK) != (ssize_t)sizeof v) {
        v = (uint16_t)(fc_mono_us() * 2654435761u >> 7);
    }
    return v;
}

void gantry_finish(fc_gantry *g, unsigned slot, int rc, const fcp_msg_t *rsp)
{
    gantry_waiter *w = g->slot[slot].waiter;
    if (w) {
        if (rsp) {
            w->rsp = *rsp;
        }
        w->rc = rc;
        w->done = 1;
        g->slot[slot].waiter = NULL;
    }
    pthread_cond_broadcast(&g->cv);
}

void gantry_fail_waiters(fc_gantry *g, int rc)
{
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        gantry_finish(g, i, rc, NULL);
    }
}

int gantry_window_open(const fc_gantry *g)
{
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        if (g->pc.slot[i].in_use && g->submitted + 1 - g->slot[i].ordinal > FCP_REPLAY_DEPTH - FCP_MAX_OUTSTANDING) {
            return 0;
        }
    }
    return 1;
}

void gantry_note_state(fc_gantry *g, uint8_t state, uint32_t epoch)
{
    if (epoch == g->state_epoch && state != g->state) {
        g->state = state;
        pthread_cond_broadcast(&g->cv);
    }
}

/* Longest time the protocol client can keep a request of this id alive (all attempts), µs. */
static int64_t budget_us(const fc_gantry *g, uint8_t id)
{
    const fcp_msg_info_t *mi = fcp_msg_info(id);
    int64_t per = (int64_t)(mi ? mi->timeout_ms : 50) * 1000 + g->pc.link_margin_us;
    return per * (1 + FCP_MAX_RETRIES) + (int64_t)WRITE_TIMEOUT_MS * 1000 * (1 + FCP_MAX_RETRIES);
}

/* Submit under mu, waiting for a free slot. Copies the frame out. Returns 0 or a result code. */
static int submit_locked(fc_gantry *g, fcp_msg_t *req, int internal, gantry_waiter *w, unsigned *slot, uint8_t *frame,
                         size_t *len)
{
    for (;;) {
        if (atomic_load(&g->closing)) {
            return FC_ERR_CLOSED;
        }
        if (!(g->connected || (internal && g->link_up))) {
            return g->resync_rc && g->link_up ? g->resync_rc : FC_ERR_DISCONNECTED;
        }
        if (!gantry_window_open(g)) {
            pthread_cond_wait(&g->cv, &g->mu); /* an old request is still unanswered: let it finish first */
            continue;
        }
        const uint8_t *fp;
        fcp_diag_t diag = {FCP_NONE_U8, 0};
        fcp_err_t e = fcp_client_submit(&g->pc, req, (uint64_t)fc_mono_us(), slot, &fp, len, &diag);
        if (e == FCP_ERR_OK) {
            memcpy(frame, fp, *len);
            g->slot[*slot] =
                (gantry_slot){.waiter = w, .sent_us = fc_mono_us(), .epoch = g->state_epoch, .ordinal = ++g->submitted};
            g->st.requests++;
            return FC_OK;
        }
        if (e != FCP_ERR_BUSY) {
            fcp_msg_t er;
            fcp_msg_init(&er, FCP_MSG_ERROR, 0);
            er.u.error = (fcp_error_msg_t){.request_id = req->id,
                                           .error = (uint8_t)e,
                                           .state = g->state,
                                           .field = diag.field,
                                           .detail = diag.detail};
            /* rejected by the codec's range check: nothing was sent; the message names the field and its range */
            const fcp_msg_info_t *mi = fcp_msg_info(req->id);
            char msg[200] = "";
            if (e == FCP_ERR_BAD_VALUE && mi && diag.field < mi->field_count) {
                const fcp_field_info_t *fi = &mi->fields[diag.field];
                snprintf(msg, sizeof msg,
                         "%s.%s must be %lld … %llu %s and obey PROTOCOL.md 4.3 (violated limit "
                         "%ld): nothing was sent",
                         mi->name, fi->name, (long long)fi->min, (unsigned long long)fi->max, fi->unit,
                         (long)diag.detail);
            }
            return gantry_fail((int)e, &er, msg[0] ? msg : NULL);
        }
        pthread_cond_wait(&g->cv, &g->mu); /* all slots busy: a completion or timeout frees one */
    }
}

static int precheck_locked(fc_gantry *g, const fcp_msg_t *req);

int gantry_request(fc_gantry *g, fcp_msg_t *req, fcp_msg_t *rsp, int internal)
{
    gantry_waiter w = {0};
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = 0;
    unsigned slot = 0;
    pthread_mutex_lock(&g->mu);
    int rc = internal ? FC_OK : precheck_locked(g, req);
    if (rc != FC_OK) {
        pthread_mutex_unlock(&g->mu);
        return rc;
    }
    rc = submit_locked(g, req, internal, &w, &slot, frame, &len);
    if (rc != FC_OK) {
        pthread_mutex_unlock(&g->mu);
        return rc > 0 ? rc : gantry_fail(rc, NULL, NULL);
    }
    int64_t give_up = fc_mono_us() + 2 * budget_us(g, req->id); /* safety net; the I/O thread normally decides */
    fcp_client_hold(&g->pc, slot); /* no retransmission may overtake this first copy (PROTOCOL.md §3) */
    pthread_mutex_unlock(&g->mu);
    int wrc = fc_transport_write(g->t, frame, len, WRITE_TIMEOUT_MS);
    (void)wrc; /* a lost write is retransmitted like a lost frame; a disconnect fails the waiter */
    pthread_mutex_lock(&g->mu);
    fcp_client_sent(&g->pc, slot, req->seq, (uint64_t)fc_mono_us());
    while (!w.done) {
        if (fc_cond_wait_until(&g->cv, &g->mu, give_up) && fc_mono_us() >= give_up) {
            break;
        }
    }
    if (!w.done) {
        if (g->slot[slot].waiter == &w) {
            g->slot[slot].waiter = NULL;
        }
        w.rc = FC_ERR_TIMEOUT;
    }
    pthread_mutex_unlock(&g->mu);
    if (rsp && (w.rc == FC_OK || w.rc > 0)) {
        *rsp = w.rsp;
    }
    if (w.rc != FC_OK) {
        return gantry_fail(w.rc, w.rc > 0 ? &w.rsp : NULL, NULL);
    }
    return FC_OK;
}

void gantry_request_async(fc_gantry *g, uint8_t id, uint16_t heartbeat_timeout_ms)
{
    fcp_msg_t req;
    fcp_msg_init(&req, id, 0);
    if (id == FCP_MSG_HEARTBEAT) {
        req.u.heartbeat.timeout_ms = heartbeat_timeout_ms;
    }
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = 0;
    unsigned slot;
    const uint8_t *fp;
    pthread_mutex_lock(&g->mu);
    if (!g->connected || !gantry_window_open(g) ||
        fcp_client_submit(&g->pc, &req, (uint64_t)fc_mono_us(), &slot, &fp, &len, NULL) != FCP_ERR_OK) {
        pthread_mutex_unlock(&g->mu);
        return; /* busy: the next tick tries again */
    }
    memcpy(frame, fp, len);
    g->slot[slot] =
        (gantry_slot){.waiter = NULL, .sent_us = fc_mono_us(), .epoch = g->state_epoch, .ordinal = ++g->submitted};
    if (id == FCP_MSG_HEARTBEAT) {
        g->st.heartbeats++;
    }
    pthread_mutex_unlock(&g->mu);
    int wrc = fc_transport_write(g->t, frame, len, WRITE_TIMEOUT_MS);
    (void)wrc; /* as in gantry_request */
}

/* Capability each request needs (0 = none) and the message shown when the controller lacks it. */
static uint32_t needed_cap(const fcp_msg_t *req, const char **what)
{
    switch (req->id) {
    case FCP_MSG_TRIGGER:
        *what = "this controller has no camera trigger output";
        return FCP_CAP_CAMERA_TRIGGER;
    case FCP_MSG_MOVE:
        *what = "this controller has no camera trigger output";
        return req->u.move.flags & FCP_MOVE_FLAG_TRIGGER ? FCP_CAP_CAMERA_TRIGGER : 0;
    case FCP_MSG_SET_AUX:
        *what = "this controller has no auxiliary outputs";
        return FCP_CAP_AUX_OUTPUTS;
    case FCP_MSG_CONFIG_SAVE:
        *what = "this controller cannot store its configuration";
        return FCP_CAP_PERSISTENT_CONFIG;
    case FCP_MSG_DETACH:
        *what = "this controller cannot enter a DFU bootloader";
        return FCP_CAP_DFU_DETACH;
    default:
        return 0;
    }
}

/* Host-side checks before a user request is sent; mu held. */
static int precheck_locked(fc_gantry *g, const fcp_msg_t *req)
{
    const char *what = "";
    uint32_t cap = needed_cap(req, &what);
    if (cap && !(g->ident.capabilities & cap)) {
        return gantry_fail(FC_ERR_UNSUPPORTED, NULL, what);
    }
    if (req->id == FCP_MSG_MOVE) { /* forget an older MOVE_DONE with this tag: wait_move must see this move's */
        size_t keep = 0;
        for (size_t i = 0; i < g->done_count; i++) {
            fcp_move_done_msg_t d = g->done[(g->done_head + i) % DONE_RING];
            if (d.move_id != req->u.move.move_id) {
                g->done[(g->done_head + keep++) % DONE_RING] = d;
            }
        }
        g->done_count = keep;
    }
    return FC_OK;
}

fc_result fc_gantry_request(fc_gantry *g, fcp_msg_t *req, fcp_msg_t *rsp)
{
    if (!g || !req) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    const fcp_msg_info_t *mi = fcp_msg_info(req->id);
    if (!mi || mi->dir != FCP_DIR_REQUEST) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, "not a request message id");
    }
    return gantry_request(g, req, rsp, 0);
}
