/* SPDX-License-Identifier: MIT */
/* Session queries and waits: identity, connection, clock mapping, statistics, events, state and move completion. */
#include <string.h>

#include "common/monotime.h"
#include "device/gantry_internal.h"

fc_result fc_gantry_identity(fc_gantry *g, fcp_identify_rsp_msg_t *out)
{
    if (!g || !out) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    pthread_mutex_lock(&g->mu);
    *out = g->ident;
    pthread_mutex_unlock(&g->mu);
    return FC_OK;
}

const char *fc_gantry_describe(fc_gantry *g)
{
    return fc_transport_describe(g->t);
}

const char *fc_gantry_serial(fc_gantry *g)
{
    return fc_transport_serial(g->t);
}

fc_transport *fc_gantry_transport(fc_gantry *g)
{
    return g->t;
}

int fc_gantry_connected(fc_gantry *g)
{
    pthread_mutex_lock(&g->mu);
    int c = g->connected;
    pthread_mutex_unlock(&g->mu);
    return c;
}

/* Wait on cv until pred(g, arg) holds, an interrupt, or the deadline; mu held. Returns 0 or a result code. */
typedef int (*gantry_pred)(fc_gantry *g, const void *arg);

static int wait_for(fc_gantry *g, gantry_pred pred, const void *arg, int timeout_ms, int fail_disconnected)
{
    int64_t deadline = fc_deadline_us(timeout_ms);
    uint32_t gen = g->interrupt_gen;
    for (;;) {
        if (pred(g, arg)) {
            return FC_OK;
        }
        if (g->interrupt_gen != gen) {
            return FC_ERR_INTERRUPTED;
        }
        if (atomic_load(&g->closing)) {
            return FC_ERR_CLOSED;
        }
        if (fail_disconnected && !g->connected) {
            return FC_ERR_DISCONNECTED;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_AGAIN;
        }
        fc_cond_wait_until(&g->cv, &g->mu, deadline);
    }
}

static int pred_connected(fc_gantry *g, const void *arg)
{
    return g->connected || (g->link_up && g->resync_rc);
}

fc_result fc_gantry_wait_connected(fc_gantry *g, int timeout_ms)
{
    pthread_mutex_lock(&g->mu);
    int rc = wait_for(g, pred_connected, NULL, timeout_ms, 0);
    if (rc == FC_OK && !g->connected) {
        rc = g->resync_rc;
    }
    pthread_mutex_unlock(&g->mu);
    if (rc == FC_ERR_AGAIN) {
        rc = FC_ERR_TIMEOUT;
    }
    return rc ? gantry_fail(rc, NULL, NULL) : FC_OK;
}

fc_clock_estimate fc_gantry_clock(fc_gantry *g)
{
    pthread_mutex_lock(&g->mu);
    fc_clock_estimate e = fc_clocksync_estimate(&g->cs);
    pthread_mutex_unlock(&g->mu);
    return e;
}

fc_result fc_gantry_device_to_host(fc_gantry *g, uint64_t device_us, int64_t *host_us, double *bound_us)
{
    if (!g || !host_us) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    pthread_mutex_lock(&g->mu);
    int rc = fc_clocksync_to_host(&g->cs, device_us, host_us, bound_us);
    pthread_mutex_unlock(&g->mu);
    return rc ? FC_ERR_AGAIN : FC_OK;
}

fc_result fc_gantry_host_to_device(fc_gantry *g, int64_t host_us, uint64_t *device_us, double *bound_us)
{
    if (!g || !device_us) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    pthread_mutex_lock(&g->mu);
    int rc = fc_clocksync_to_device(&g->cs, host_us, device_us, bound_us);
    pthread_mutex_unlock(&g->mu);
    return rc ? FC_ERR_AGAIN : FC_OK;
}

void fc_gantry_get_stats(fc_gantry *g, fc_gantry_stats *out)
{
    pthread_mutex_lock(&g->mu);
    *out = g->st;
    out->events_dropped = fc_evq_dropped(&g->q);
    pthread_mutex_unlock(&g->mu);
}

fc_result fc_gantry_next_event(fc_gantry *g, fc_gantry_event *ev, int timeout_ms)
{
    if (!g || !ev) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return fc_evq_pop(&g->q, ev, timeout_ms);
}

void fc_gantry_set_callback(fc_gantry *g, fc_gantry_event_cb cb, void *user)
{
    pthread_mutex_lock(&g->mu);
    g->cb = cb;
    g->user = user;
    pthread_mutex_unlock(&g->mu);
}

static int pred_state(fc_gantry *g, const void *arg)
{
    return g->connected && ((1u << g->state) & *(const unsigned *)arg);
}

fc_result fc_gantry_wait_state(fc_gantry *g, unsigned state_mask, int timeout_ms, uint8_t *state)
{
    if (!g || !state_mask) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    pthread_mutex_lock(&g->mu);
    int rc = wait_for(g, pred_state, &state_mask, timeout_ms, 1);
    if (state) {
        *state = g->state;
    }
    pthread_mutex_unlock(&g->mu);
    return rc;
}

typedef struct move_query {
    uint16_t id;
    fcp_move_done_msg_t *out;
} move_query;

static int pred_move(fc_gantry *g, const void *arg)
{
    const move_query *q = arg;
    for (size_t i = g->done_count; i-- > 0;) { /* newest first */
        const fcp_move_done_msg_t *d = &g->done[(g->done_head + i) % DONE_RING];
        if (d->move_id == q->id) {
            if (q->out) {
                *q->out = *d;
            }
            return 1;
        }
    }
    return 0;
}

fc_result fc_gantry_wait_move(fc_gantry *g, uint16_t move_id, int timeout_ms, fcp_move_done_msg_t *out)
{
    if (!g) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    move_query q = {move_id, out};
    pthread_mutex_lock(&g->mu);
    int rc = wait_for(g, pred_move, &q, timeout_ms, 1);
    pthread_mutex_unlock(&g->mu);
    return rc;
}

void fc_gantry_interrupt(fc_gantry *g)
{
    pthread_mutex_lock(&g->mu);
    g->interrupt_gen++;
    pthread_cond_broadcast(&g->cv);
    pthread_mutex_unlock(&g->mu);
    fc_evq_wake(&g->q);
}
