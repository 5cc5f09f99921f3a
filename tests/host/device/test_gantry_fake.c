/* SPDX-License-Identifier: MIT */
/* The controller client against a loopback device: requests, events, lossy link, unplug/replug, version. */
#include <pthread.h>
#include <string.h>

#include "check.h"
#include "common/monotime.h"
#include "fakedev.h"
#include "fcproto/fcproto.h"
#include "filtercam/gantry.h"

static fc_gantry *open_fake(const fakedev_cfg *cfg, fakedev **d)
{
    fc_transport *t = NULL;
    *d = fakedev_create(cfg, &t);
    fc_gantry_options o;
    fc_gantry_options_init(&o);
    o.heartbeat_ms = 20;
    fc_gantry *g = NULL;
    int rc = fc_gantry_open_transport(t, &o, &g);
    EXPECT_RC(rc, FC_OK);
    return g;
}

static const fakedev_cfg clean = {.proto_major = FCP_PROTO_MAJOR, .clock_offset_us = 123456789, .seed = 1};

static void test_basic(void)
{
    fakedev *d;
    fc_gantry *g = open_fake(&clean, &d);
    if (!g) {
        return;
    }
    fcp_identify_rsp_msg_t id;
    EXPECT_RC(fc_gantry_identity(g, &id), FC_OK);
    EXPECT_EQ(id.proto_major, FCP_PROTO_MAJOR);
    EXPECT(fc_gantry_connected(g));
    fcp_status_rsp_msg_t st;
    EXPECT_RC(fc_gantry_get_status(g, &st), FC_OK);
    EXPECT_EQ(st.state, FCP_STATE_UNHOMED);
    /* Device refusals come back as the protocol code with the ERROR details. */
    EXPECT_RC(fc_gantry_home(g, 1, NULL), FCP_ERR_NOT_SUPPORTED);
    EXPECT_EQ(fc_gantry_last_error()->request_id, FCP_MSG_HOME);
    /* The codec's range check refuses before sending. */
    EXPECT_RC(fc_gantry_trigger(g, 0, 1, 0, NULL), FCP_ERR_BAD_VALUE);
    EXPECT_EQ(fakedev_triggers_executed(d), 0);
    /* Trigger events are mapped to host time within the stated bound. */
    int64_t before = fc_mono_us();
    EXPECT_RC(fc_gantry_trigger(g, 100, 3, 1000, NULL), FC_OK);
    int64_t after = fc_mono_us();
    int seen = 0;
    fc_gantry_event ev;
    while (seen < 3 && fc_gantry_next_event(g, &ev, 500) == FC_OK) {
        if (ev.kind != FC_EVENT_DEVICE || ev.msg.id != FCP_MSG_TRIGGER_FIRED) {
            continue;
        }
        EXPECT_EQ(ev.msg.u.trigger_fired.index, seen);
        EXPECT(ev.time_mapped);
        /* The fake's clock is host + offset: the mapped time must fall inside the request's window. */
        EXPECT(ev.host_us >= before - (int64_t)ev.host_bound_us - 1);
        EXPECT(ev.host_us <= after + (int64_t)ev.host_bound_us + 1);
        seen++;
    }
    EXPECT_EQ(seen, 3);
    fc_clock_estimate ce = fc_gantry_clock(g);
    EXPECT(ce.valid);
    EXPECT(ce.bound_us < 5000.0);
    fc_gantry_close(g);
    fakedev_destroy(d);
}

typedef struct lossy_worker {
    fc_gantry *g;
    int ok, timeouts;
    pthread_t th;
} lossy_worker;

static void count(lossy_worker *w, int rc)
{
    w->ok += rc == FC_OK;
    w->timeouts += rc == FC_ERR_TIMEOUT;
}

/* One of four concurrent callers (so up to FCP_MAX_OUTSTANDING requests are in flight). */
static void *lossy_main(void *arg)
{
    lossy_worker *w = arg;
    for (int i = 0; i < 250; i++) {
        count(w, fc_gantry_trigger(w->g, 10, 1, 0, NULL));
        count(w, fc_gantry_set_aux(w->g, 1, (uint8_t)(i & 1), NULL));
    }
    return NULL;
}

/* 5 % dropped and 1 % corrupted both ways over 2000 commands from four threads, with heartbeats running:
 * every command succeeds, executed exactly once: with the protocol's 8 retransmissions a timeout has probability
 * ~3e-9 per command at this loss rate (~11.5 % per attempt), so none is lost. */
static void test_lossy(void)
{
    fakedev_cfg cfg = clean;
    cfg.drop_out = cfg.drop_in = 0.05;
    cfg.corrupt_out = cfg.corrupt_in = 0.01;
    cfg.seed = 42;
    fakedev *d;
    fc_gantry *g = open_fake(&cfg, &d);
    if (!g) {
        return;
    }
    lossy_worker w[4];
    int ok = 0, timeouts = 0;
    for (int i = 0; i < 4; i++) {
        w[i] = (lossy_worker){.g = g};
        EXPECT_EQ(pthread_create(&w[i].th, NULL, lossy_main, &w[i]), 0);
    }
    for (int i = 0; i < 4; i++) {
        pthread_join(w[i].th, NULL);
        ok += w[i].ok;
        timeouts += w[i].timeouts;
    }
    EXPECT_EQ(ok + timeouts, 2000); /* nothing fails any other way */
    EXPECT_EQ(timeouts, 0);         /* no command lost */
    uint64_t executed = fakedev_triggers_executed(d) + fakedev_aux_executed(d);
    EXPECT(executed >= (uint64_t)ok);
    EXPECT(executed <= (uint64_t)(ok + timeouts)); /* none executed twice */
    fc_gantry_stats st;
    fc_gantry_get_stats(g, &st);
    EXPECT(st.retransmissions > 0);
    EXPECT(fakedev_frames_dropped(d) > 0);
    fc_gantry_close(g);
    fakedev_destroy(d);
}

typedef struct slow_trigger {
    fc_gantry *g;
    int rc;
    pthread_t th;
} slow_trigger;

static void *slow_trigger_main(void *arg)
{
    slow_trigger *s = arg;
    s->rc = fc_gantry_trigger(s->g, 10, 1, 0, NULL);
    return NULL;
}

/* The first copy of a request reaches the link long after it was numbered (its writer stalls for three of its
 * timeouts) while another thread keeps the link busy. No retransmission may overtake that first copy: had one been
 * answered, the window would have moved on, the device forgotten the request, and the late first copy executed it
 * a second time (the bug this guards against: 2001 pulses for 2000 triggers on a loaded machine). */
static void test_slow_first_write(void)
{
    fakedev *d;
    fc_gantry *g = open_fake(&clean, &d);
    if (!g) {
        return;
    }
    const fcp_msg_info_t *mi = fcp_msg_info(FCP_MSG_TRIGGER);
    uint32_t stall_ms = 3u * (mi->timeout_ms + FCP_LINK_MARGIN_US / 1000u);
    fakedev_stall_next_write(d, FCP_MSG_TRIGGER, stall_ms);
    slow_trigger s = {.g = g};
    int64_t t0 = fc_mono_us();
    EXPECT_EQ(pthread_create(&s.th, NULL, slow_trigger_main, &s), 0);
    int statuses = 0;
    while (fc_mono_us() - t0 < (int64_t)stall_ms * 1000 && statuses < 200) { /* more than the replay depth */
        statuses += fc_gantry_get_status(g, NULL) == FC_OK;
    }
    pthread_join(s.th, NULL);
    EXPECT_RC(s.rc, FC_OK);
    EXPECT(fc_mono_us() - t0 >= (int64_t)stall_ms * 1000); /* answered only once its first copy was delivered */
    EXPECT_EQ(fakedev_triggers_executed(d), 1);
    fc_gantry_close(g);
    fakedev_destroy(d);
}

static void test_unplug(void)
{
    fakedev *d;
    fc_gantry *g = open_fake(&clean, &d);
    if (!g) {
        return;
    }
    fakedev_set_plugged(d, 0);
    fc_gantry_event ev;
    int rc;
    while ((rc = fc_gantry_next_event(g, &ev, 1000)) == FC_OK && ev.kind != FC_EVENT_DISCONNECTED) {
    }
    EXPECT_RC(rc, FC_OK);
    EXPECT_RC(fc_gantry_get_status(g, NULL), FC_ERR_DISCONNECTED);
    fakedev_set_plugged(d, 1);
    EXPECT_RC(fc_gantry_wait_connected(g, 3000), FC_OK);
    while ((rc = fc_gantry_next_event(g, &ev, 1000)) == FC_OK && ev.kind != FC_EVENT_RECONNECTED) {
    }
    EXPECT_RC(rc, FC_OK);
    EXPECT_EQ(ev.msg.id, FCP_MSG_STATUS_RSP);
    EXPECT_RC(fc_gantry_get_status(g, NULL), FC_OK);
    fc_gantry_close(g);
    fakedev_destroy(d);
}

static void test_version(void)
{
    fakedev_cfg cfg = clean;
    cfg.proto_major = FCP_PROTO_MAJOR + 1;
    fc_transport *t = NULL;
    fakedev *d = fakedev_create(&cfg, &t);
    fc_gantry *g = NULL;
    EXPECT_RC(fc_gantry_open_transport(t, NULL, &g), FC_ERR_VERSION);
    EXPECT(g == NULL);
    const char *msg = fc_gantry_last_error()->message;
    char dev[8], host[8];
    snprintf(dev, sizeof dev, "%d.", FCP_PROTO_MAJOR + 1);
    snprintf(host, sizeof host, "%d.", FCP_PROTO_MAJOR);
    EXPECT(strstr(msg, dev) != NULL); /* names both versions */
    EXPECT(strstr(msg, host) != NULL);
    fakedev_destroy(d);
}

/* The options' size rule: any layout from the first published one up to ours; nothing smaller or larger. A caller's
 * struct of exactly the 1.0 size is read field by field, the rest defaulted. */
static void test_options_size(void)
{
    fc_gantry_options sizes[3];
    size_t want[3] = {FC_GANTRY_OPTIONS_SIZE_1_0 - 1, sizeof(fc_gantry_options) + 8, FC_GANTRY_OPTIONS_SIZE_1_0};
    for (int i = 0; i < 3; i++) {
        fc_gantry_options_init(&sizes[i]);
        sizes[i].size = want[i];
        fc_transport *t = NULL;
        fakedev *d = fakedev_create(&clean, &t);
        fc_gantry *g = NULL;
        EXPECT_RC(fc_gantry_open_transport(t, &sizes[i], &g), i < 2 ? FC_ERR_INVALID_ARGUMENT : FC_OK);
        EXPECT((g != NULL) == (i == 2));
        fc_gantry_close(g);
        fakedev_destroy(d);
    }
}

int main(void)
{
    test_options_size();
    test_basic();
    test_lossy();
    test_slow_first_write();
    test_unplug();
    test_version();
    TEST_DONE();
}
