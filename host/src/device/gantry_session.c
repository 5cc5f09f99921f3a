/* SPDX-License-Identifier: MIT */
/* Session lifecycle: open (identify, version check, clock seed), the worker thread (callbacks, resync), close. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "device/gantry_internal.h"

void fc_gantry_options_init(fc_gantry_options *o)
{
    memset(o, 0, sizeof *o);
    o->size = sizeof *o;
    o->heartbeat_ms = 250;
    o->watchdog_ms = -1;
    o->clock_sync_ms = 1000;
    o->event_queue_len = 256;
    o->link_margin_ms = -1;
}

/* The link margin: the option, else $FILTERCAM_LINK_MARGIN_MS, else the protocol's USB margin. */
static uint32_t link_margin_us(const fc_gantry_options *o)
{
    if (o->link_margin_ms >= 0) {
        return (uint32_t)o->link_margin_ms * 1000u;
    }
    const char *env = getenv("FILTERCAM_LINK_MARGIN_MS");
    char *end;
    long ms = env ? strtol(env, &end, 10) : -1;
    return env && *env && !*end && ms >= 0 && ms <= 60000 ? (uint32_t)ms * 1000u : FCP_LINK_MARGIN_US;
}

int gantry_setup_session(fc_gantry *g, fcp_status_rsp_msg_t *status)
{
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_IDENTIFY, 0);
    req.u.identify = (fcp_identify_msg_t){.host_major = FCP_PROTO_MAJOR, .host_minor = FCP_PROTO_MINOR};
    int rc = gantry_request(g, &req, &rsp, 1);
    if (rc != FC_OK) {
        return rc;
    }
    if (rsp.id != FCP_MSG_IDENTIFY_RSP) {
        return gantry_fail(FC_ERR_PROTOCOL, NULL, "IDENTIFY was not answered with IDENTIFY_RSP");
    }
    char msg[256];
    if (fcp_version_check(rsp.u.identify_rsp.proto_major, rsp.u.identify_rsp.proto_minor, msg, sizeof msg) !=
        FCP_ERR_OK) {
        return gantry_fail(FC_ERR_VERSION, NULL, msg);
    }
    pthread_mutex_lock(&g->mu);
    g->ident = rsp.u.identify_rsp;
    pthread_mutex_unlock(&g->mu);
    for (int i = 0; i < CLOCK_SEED_SAMPLES; i++) {
        fcp_msg_init(&req, FCP_MSG_CLOCK_QUERY, 0);
        if ((rc = gantry_request(g, &req, &rsp, 1)) != FC_OK) {
            return rc;
        }
    }
    pthread_mutex_lock(&g->mu);
    int wd = g->watchdog_ms;
    pthread_mutex_unlock(&g->mu);
    if (wd >= 0) { /* arm the watchdog before the session is handed out (also after every reconnect) */
        fcp_msg_init(&req, FCP_MSG_HEARTBEAT, 0);
        req.u.heartbeat.timeout_ms = (uint16_t)wd;
        if ((rc = gantry_request(g, &req, &rsp, 1)) != FC_OK) {
            return rc;
        }
    }
    fcp_msg_init(&req, FCP_MSG_GET_STATUS, 0);
    if ((rc = gantry_request(g, &req, &rsp, 1)) != FC_OK) {
        return rc;
    }
    int64_t now = fc_mono_us();
    pthread_mutex_lock(&g->mu);
    g->state = rsp.u.status_rsp.state;
    g->state_epoch++;
    g->connected = 1;
    g->resync_rc = 0;
    g->next_heartbeat_us = now;
    g->next_clock_us = now + (int64_t)g->clock_sync_ms * 1000;
    pthread_cond_broadcast(&g->cv);
    pthread_mutex_unlock(&g->mu);
    if (status) {
        *status = rsp.u.status_rsp;
    }
    return FC_OK;
}

/* After a replug: re-identify and report the true state (or why the device cannot be used). */
static void resync(fc_gantry *g)
{
    fcp_status_rsp_msg_t st;
    int rc = gantry_setup_session(g, &st);
    fc_gantry_event ev = {.received_us = fc_mono_us(), .rc = rc};
    if (rc == FC_OK) {
        ev.kind = FC_EVENT_RECONNECTED;
        fcp_msg_init(&ev.msg, FCP_MSG_STATUS_RSP, 0);
        ev.msg.u.status_rsp = st;
        ev.has_time = 1;
        ev.device_us = st.time_us;
        ev.time_mapped = fc_gantry_device_to_host(g, st.time_us, &ev.host_us, &ev.host_bound_us) == 0;
    } else {
        ev.kind = FC_EVENT_RESYNC_FAILED;
        pthread_mutex_lock(&g->mu);
        g->resync_rc = rc;
        pthread_cond_broadcast(&g->cv);
        pthread_mutex_unlock(&g->mu);
    }
    gantry_emit(g, &ev);
}

static void *worker_main(void *arg)
{
    fc_gantry *g = arg;
    while (!atomic_load(&g->closing)) {
        pthread_mutex_lock(&g->mu);
        int rs = g->resync_pending, sp = g->status_pending && g->connected;
        g->resync_pending = 0;
        if (sp) {
            g->status_pending = 0;
        }
        fc_gantry_event_cb cb = g->cb;
        void *user = g->user;
        pthread_mutex_unlock(&g->mu);
        if (rs) {
            resync(g);
        }
        if (sp) {
            fcp_status_rsp_msg_t st;
            int rc = fc_gantry_get_status(g, &st); /* after an event gap: refresh the client's view of the state */
            (void)rc;
        }
        fc_gantry_event ev;
        int rc = fc_evq_pop(&g->cbq, &ev, IO_POLL_MS);
        if (rc == FC_ERR_CLOSED) {
            break;
        }
        if (rc == FC_OK && cb) {
            cb(&ev, user);
        }
    }
    return NULL;
}

static void destroy(fc_gantry *g)
{
    atomic_store(&g->closing, 1);
    pthread_mutex_lock(&g->mu);
    gantry_fail_waiters(g, FC_ERR_CLOSED);
    pthread_mutex_unlock(&g->mu);
    fc_transport_wake(g->t);
    fc_evq_close(&g->cbq);
    fc_evq_close(&g->q);
    if (g->io_started) {
        pthread_join(g->io, NULL);
    }
    if (g->worker_started) {
        pthread_join(g->worker, NULL);
    }
    fc_transport_close(g->t);
    fc_evq_destroy(&g->q);
    fc_evq_destroy(&g->cbq);
    pthread_cond_destroy(&g->cv);
    pthread_mutex_destroy(&g->mu);
    free(g);
}

/* The caller's options over the defaults: an older caller's smaller struct (size from FC_GANTRY_OPTIONS_SIZE_1_0 up
 * to ours) gets the defaults for the fields it does not know; a size outside that range is rejected. */
static int options_from_caller(const fc_gantry_options *o, fc_gantry_options *full)
{
    fc_gantry_options_init(full);
    if (!o) {
        return 1;
    }
    if (o->size < FC_GANTRY_OPTIONS_SIZE_1_0 || o->size > sizeof *full) {
        return 0;
    }
    memcpy(full, o, o->size);
    full->size = sizeof *full;
    return 1;
}

fc_result fc_gantry_open_transport(fc_transport *t, const fc_gantry_options *caller, fc_gantry **out)
{
    fc_gantry_options full;
    const fc_gantry_options *o = &full;
    if (!t || !out || !options_from_caller(caller, &full) || o->event_queue_len == 0 || o->heartbeat_ms < 0 ||
        o->watchdog_ms < -1 || o->watchdog_ms > 60000 || o->clock_sync_ms < 0 || o->link_margin_ms < -1 ||
        o->link_margin_ms > 60000) {
        fc_transport_close(t);
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    *out = NULL;
    fc_gantry *g = calloc(1, sizeof *g);
    if (!g || fc_evq_init(&g->q, sizeof(fc_gantry_event), o->event_queue_len) != FC_OK) {
        free(g);
        fc_transport_close(t);
        return gantry_fail(FC_ERR_NO_MEMORY, NULL, NULL);
    }
    g->t = t;
    if (fc_evq_init(&g->cbq, sizeof(fc_gantry_event), o->event_queue_len) != FC_OK ||
        pthread_mutex_init(&g->mu, NULL) || fc_cond_init_mono(&g->cv)) {
        fc_evq_destroy(&g->q);
        free(g);
        fc_transport_close(t);
        return gantry_fail(FC_ERR_NO_MEMORY, NULL, NULL);
    }
    g->heartbeat_ms = o->heartbeat_ms;
    g->watchdog_ms = o->watchdog_ms;
    g->clock_sync_ms = o->clock_sync_ms;
    g->link_margin_us = link_margin_us(o);
    g->cb = o->on_event;
    g->user = o->user;
    g->link_up = 1;
    fcp_client_init(&g->pc, gantry_random_seq(), g->link_margin_us);
    fcp_stream_init(&g->stream);
    fc_clocksync_reset(&g->cs);
    if (pthread_create(&g->io, NULL, gantry_io_main, g)) {
        destroy(g);
        return gantry_fail(FC_ERR_NO_MEMORY, NULL, NULL);
    }
    g->io_started = 1;
    int rc = gantry_setup_session(g, NULL);
    if (rc != FC_OK) {
        fc_gantry_error keep = *fc_gantry_last_error();
        destroy(g);
        return gantry_fail(rc, NULL, keep.message);
    }
    if (pthread_create(&g->worker, NULL, worker_main, g)) {
        destroy(g);
        return gantry_fail(FC_ERR_NO_MEMORY, NULL, NULL);
    }
    g->worker_started = 1;
    *out = g;
    return FC_OK;
}

fc_result fc_gantry_open(const fc_gantry_options *caller, fc_gantry **out)
{
    fc_gantry_options full;
    const fc_gantry_options *o = &full;
    if (!out || !options_from_caller(caller, &full)) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    fc_transport *t = NULL;
    int rc = fc_transport_open_spec(o->transport, o->serial, &t);
    if (rc != FC_OK) {
        char msg[320];
        snprintf(msg, sizeof msg, "%s (transport %s%s%s)", fc_result_message(rc), o->transport ? o->transport : "usb",
                 o->serial && *o->serial ? ", serial " : "", o->serial && *o->serial ? o->serial : "");
        return gantry_fail(rc, NULL, msg);
    }
    return fc_gantry_open_transport(t, o, out);
}

fc_result fc_gantry_identify(fc_gantry *g, fcp_identify_rsp_msg_t *out)
{
    if (!g) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    int rc = gantry_setup_session(g, NULL); /* a new IDENTIFY starts a new session on the device */
    if (rc == FC_OK && out) {
        rc = fc_gantry_identity(g, out);
    }
    return rc;
}

void fc_gantry_close(fc_gantry *g)
{
    if (g) {
        destroy(g);
    }
}
