/* SPDX-License-Identifier: MIT */
/* The I/O thread: receive and match frames, queue events, retransmit, heartbeat, detect unplug and reopen. */
#include <string.h>

#include "common/monotime.h"
#include "device/gantry_internal.h"

/* Device time carried by a response or event, if any. */
static int msg_time(const fcp_msg_t *m, uint64_t *t)
{
    switch (m->id) {
    case FCP_MSG_STATUS_RSP:
        *t = m->u.status_rsp.time_us;
        return 1;
    case FCP_MSG_CLOCK:
        *t = m->u.clock.time_us;
        return 1;
    case FCP_MSG_MOVE_DONE:
        *t = m->u.move_done.time_us;
        return 1;
    case FCP_MSG_HOMED:
        *t = m->u.homed.time_us;
        return 1;
    case FCP_MSG_TRIGGER_FIRED:
        *t = m->u.trigger_fired.time_us;
        return 1;
    case FCP_MSG_LIMIT_HIT:
        *t = m->u.limit_hit.time_us;
        return 1;
    case FCP_MSG_FAULT:
        *t = m->u.fault.time_us;
        return 1;
    case FCP_MSG_WATCHDOG_EXPIRED:
        *t = m->u.watchdog_expired.time_us;
        return 1;
    case FCP_MSG_QUEUE_LOW:
        *t = m->u.queue_low.time_us;
        return 1;
    case FCP_MSG_STATE_CHANGED:
        *t = m->u.state_changed.time_us;
        return 1;
    default:
        return 0;
    }
}

/* State carried by a response, if any. */
static int rsp_state(const fcp_msg_t *m, uint8_t *s)
{
    switch (m->id) {
    case FCP_MSG_ACK:
        *s = m->u.ack.state;
        return 1;
    case FCP_MSG_ERROR:
        *s = m->u.error.state;
        return 1;
    case FCP_MSG_STATUS_RSP:
        *s = m->u.status_rsp.state;
        return 1;
    default:
        return 0;
    }
}

/* A response: free its slot, feed the clock estimator, update the state, wake its waiter. */
static void on_response(fc_gantry *g, const fcp_msg_t *m, int64_t now)
{
    pthread_mutex_lock(&g->mu);
    unsigned s = FCP_MAX_OUTSTANDING;
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        if (g->pc.slot[i].in_use && g->pc.slot[i].seq == m->seq) {
            s = i;
        }
    }
    uint8_t attempts = s < FCP_MAX_OUTSTANDING ? g->pc.slot[s].attempts : 0;
    unsigned slot;
    if (fcp_client_match(&g->pc, m, &slot) != FCP_ERR_OK) {
        g->st.responses_dup++; /* a late duplicate after a retransmission */
        pthread_mutex_unlock(&g->mu);
        return;
    }
    gantry_slot *gs = &g->slot[slot];
    uint64_t dev;
    if (attempts == 1 && msg_time(m, &dev)) { /* a retransmitted request's round trip is ambiguous */
        fc_clocksync_add(&g->cs, &(fc_clock_sample){.host_send_us = gs->sent_us, .host_recv_us = now, .dev_us = dev});
    }
    uint8_t st;
    if (rsp_state(m, &st)) {
        gantry_note_state(g, st, gs->epoch);
    }
    gantry_finish(g, slot, m->id == FCP_MSG_ERROR ? m->u.error.error : FC_OK, m);
    pthread_mutex_unlock(&g->mu);
}

/* An event: sequence accounting, time mapping, client-side state, then the queue and the callback. */
static void on_event(fc_gantry *g, const fcp_msg_t *m, int64_t now)
{
    fc_gantry_event ev = {.kind = FC_EVENT_DEVICE, .msg = *m, .received_us = now};
    pthread_mutex_lock(&g->mu);
    uint16_t lost = fcp_client_event(&g->pc, m->seq);
    g->st.events++;
    g->st.events_lost += lost;
    ev.has_time = msg_time(m, &ev.device_us);
    if (ev.has_time) {
        ev.time_mapped = fc_clocksync_to_host(&g->cs, ev.device_us, &ev.host_us, &ev.host_bound_us) == 0;
    }
    if (m->id == FCP_MSG_STATE_CHANGED) {
        g->state = m->u.state_changed.new_state;
        g->state_epoch++;
    } else if (m->id == FCP_MSG_MOVE_DONE) {
        g->done[(g->done_head + g->done_count) % DONE_RING] = m->u.move_done;
        if (g->done_count < DONE_RING) {
            g->done_count++;
        } else {
            g->done_head = (g->done_head + 1) % DONE_RING;
        }
    }
    if (lost) {
        g->status_pending = 1;
    }
    pthread_cond_broadcast(&g->cv);
    pthread_mutex_unlock(&g->mu);
    if (lost) {
        fc_gantry_event le = {.kind = FC_EVENT_LOST, .received_us = now, .lost = lost};
        gantry_emit(g, &le);
    }
    gantry_emit(g, &ev);
}

static void on_frame(fc_gantry *g, const fcp_frame_t *f, int64_t now)
{
    fcp_msg_t m;
    if (fcp_msg_from_frame(f, &m, NULL) != FCP_ERR_OK) {
        pthread_mutex_lock(&g->mu);
        g->st.frames_bad++; /* unknown id or bad layout from a newer minor: ignored */
        pthread_mutex_unlock(&g->mu);
        return;
    }
    const fcp_msg_info_t *mi = fcp_msg_info(m.id);
    if (mi->dir == FCP_DIR_RESPONSE) {
        on_response(g, &m, now);
    } else if (mi->dir == FCP_DIR_EVENT) {
        on_event(g, &m, now);
    }
}

/* Until AGAIN, not until the input is used up: a rejected candidate can leave whole frames in the decoder. */
static void feed(fc_gantry *g, const uint8_t *data, size_t len, int64_t now)
{
    for (fcp_err_t e = FCP_ERR_OK; e != FCP_ERR_AGAIN;) {
        size_t used = 0;
        fcp_frame_t f;
        e = fcp_stream_feed(&g->stream, data, len, &used, &f);
        if (e == FCP_ERR_OK) {
            on_frame(g, &f, now);
        } else if (e != FCP_ERR_AGAIN && e != FCP_ERR_GARBAGE) {
            pthread_mutex_lock(&g->mu);
            g->st.frames_bad++;
            pthread_mutex_unlock(&g->mu);
        }
        data += used;
        len -= used;
    }
}

/* Retransmit what is due and fail what has exhausted its retries. */
static void poll_retransmit(fc_gantry *g)
{
    for (;;) {
        uint8_t frame[FCP_MAX_FRAME];
        const uint8_t *fp;
        size_t len;
        unsigned slot;
        uint16_t seq;
        pthread_mutex_lock(&g->mu);
        fcp_err_t e = fcp_client_poll(&g->pc, (uint64_t)fc_mono_us(), &slot, &seq, &fp, &len);
        if (e == FCP_ERR_TIMEOUT) {
            g->st.timeouts++;
            gantry_finish(g, slot, FC_ERR_TIMEOUT, NULL);
            pthread_mutex_unlock(&g->mu);
            continue;
        }
        if (e != FCP_ERR_OK) {
            pthread_mutex_unlock(&g->mu);
            return;
        }
        memcpy(frame, fp, len);
        g->st.retransmissions++;
        pthread_mutex_unlock(&g->mu);
        int wrc = fc_transport_write(g->t, frame, len, WRITE_TIMEOUT_MS);
        (void)wrc; /* failure = another lost attempt; the next poll decides */
    }
}

/* Heartbeats and clock queries when due. */
static void keepalive(fc_gantry *g, int64_t now)
{
    pthread_mutex_lock(&g->mu);
    int hb = g->heartbeat_ms > 0 && now >= g->next_heartbeat_us;
    int ck = g->clock_sync_ms > 0 && now >= g->next_clock_us;
    int wd = g->watchdog_ms;
    if (hb) { /* PROTOCOL.md §3: a heartbeat at least every third of the watchdog timeout */
        int every = wd > 0 && wd / 3 < g->heartbeat_ms ? wd / 3 : g->heartbeat_ms;
        g->next_heartbeat_us = now + (int64_t)(every > 0 ? every : 1) * 1000;
    }
    if (ck) {
        g->next_clock_us = now + (int64_t)g->clock_sync_ms * 1000;
    }
    pthread_mutex_unlock(&g->mu);
    if (hb && wd >= 0) {
        gantry_request_async(g, FCP_MSG_HEARTBEAT, (uint16_t)wd);
    }
    if (ck || (hb && wd < 0)) { /* without HEARTBEAT a clock query keeps the device's watchdog fed */
        gantry_request_async(g, FCP_MSG_CLOCK_QUERY, 0);
    }
}

/* How long the next read may block: until the next retransmission, keepalive or IO_POLL_MS. */
static int read_timeout_ms(fc_gantry *g, int64_t now)
{
    pthread_mutex_lock(&g->mu);
    int64_t t = now + IO_POLL_MS * 1000;
    uint64_t d = fcp_client_next_deadline(&g->pc);
    if (d != UINT64_MAX && (int64_t)d < t) {
        t = (int64_t)d;
    }
    if (g->connected && g->heartbeat_ms > 0 && g->next_heartbeat_us < t) {
        t = g->next_heartbeat_us;
    }
    if (g->connected && g->clock_sync_ms > 0 && g->next_clock_us < t) {
        t = g->next_clock_us;
    }
    pthread_mutex_unlock(&g->mu);
    return t <= now ? 0 : (int)((t - now + 999) / 1000);
}

static void on_disconnect(fc_gantry *g)
{
    pthread_mutex_lock(&g->mu);
    int was = g->link_up;
    g->link_up = 0;
    g->connected = 0;
    g->resync_rc = 0;
    gantry_fail_waiters(g, FC_ERR_DISCONNECTED);
    fcp_client_init(&g->pc, gantry_random_seq(), g->link_margin_us);
    fc_clocksync_reset(&g->cs);
    if (was) {
        g->st.disconnects++;
    }
    pthread_mutex_unlock(&g->mu);
    if (was) {
        fc_gantry_event ev = {.kind = FC_EVENT_DISCONNECTED, .received_us = fc_mono_us()};
        gantry_emit(g, &ev);
    }
}

/* Reopen by serial; on success hand the re-identification to the worker. */
static void try_reopen(fc_gantry *g)
{
    if (fc_transport_reopen(g->t, REOPEN_SLICE_MS) != FC_OK) {
        return;
    }
    fcp_stream_init(&g->stream);
    pthread_mutex_lock(&g->mu);
    g->link_up = 1;
    g->resync_pending = 1;
    g->st.reconnects++;
    pthread_mutex_unlock(&g->mu);
    fc_evq_wake(&g->cbq);
}

void *gantry_io_main(void *arg)
{
    fc_gantry *g = arg;
    uint8_t buf[1024];
    while (!atomic_load(&g->closing)) {
        pthread_mutex_lock(&g->mu);
        int up = g->link_up;
        pthread_mutex_unlock(&g->mu);
        if (!up) {
            try_reopen(g);
            continue;
        }
        int64_t now = fc_mono_us();
        size_t got = 0;
        int rc = fc_transport_read(g->t, buf, sizeof buf, &got, read_timeout_ms(g, now));
        if (rc == FC_OK) {
            feed(g, buf, got, fc_mono_us());
        } else if (rc == FC_ERR_DISCONNECTED || rc == FC_ERR_IO) {
            on_disconnect(g);
            continue;
        }
        poll_retransmit(g);
        pthread_mutex_lock(&g->mu);
        int conn = g->connected;
        pthread_mutex_unlock(&g->mu);
        if (conn) {
            keepalive(g, fc_mono_us());
        }
    }
    return NULL;
}
