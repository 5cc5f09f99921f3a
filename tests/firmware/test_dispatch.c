/* Dispatch: every frame of protocol/vectors sent to the device gets the answer PROTOCOL.md prescribes; every
 * request in every state (the acceptance table plus the documented transitions); duplicate suppression.
 * BOOT is not reachable from outside (it exists only inside fw_core_init, before the first poll), so its column
 * is covered by the codec's table test, not here.
 * SPDX-License-Identifier: MIT */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fwcore/config_fields.h"
#include "tdev.h"

#define HZ 96000000u

static const char *g_vectors = "protocol/vectors";

/* Value of key=... in a vector line (copied into out), or false. */
static bool token(const char *line, const char *key, char *out, size_t cap)
{
    size_t kl = strlen(key);
    for (const char *p = line; (p = strstr(p, key)) != NULL; p += kl) {
        if ((p == line || p[-1] == ' ') && p[kl] == '=') {
            const char *v = p + kl + 1;
            size_t n = strcspn(v, " \n");
            if (n >= cap) {
                return false;
            }
            memcpy(out, v, n);
            out[n] = '\0';
            return true;
        }
    }
    return false;
}

static size_t unhex(const char *h, uint8_t *out, size_t cap)
{
    size_t n = strlen(h) / 2;
    for (size_t i = 0; i < n && i < cap; i++) {
        unsigned v;
        sscanf(h + 2 * i, "%2x", &v);
        out[i] = (uint8_t)v;
    }
    return n < cap ? n : cap;
}

/* UNHOMED with axes 0..2 configured (the test defaults). */
static struct tdev *neutral(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    for (uint8_t a = 0; a < 3; a++) {
        EXPECT_EQ(tdev_configure(d, a, NULL), FCP_MSG_ACK);
    }
    tdev_clear_events(d);
    return d;
}

/* Feed raw bytes and run until quiet; return the number of responses collected into rsp[]. */
static size_t exchange(struct tdev *d, const uint8_t *bytes, size_t n, fcp_msg_t *rsp, size_t cap)
{
    size_t got = 0;
    thal_send(&d->hal, bytes, n);
    for (int i = 0; i < 200; i++) {
        d->have_rsp = false;
        thal_run(&d->hal, d->hal.poll_ticks);
        /* collect responses one poll at a time (tdev_collect keeps only the last one) */
        size_t off = 0;
        for (fcp_err_t e = FCP_ERR_OK; e != FCP_ERR_AGAIN;) {
            size_t used;
            fcp_frame_t f;
            e = fcp_stream_feed(&d->rx, d->hal.host + off, d->hal.host_len - off, &used, &f);
            off += used;
            fcp_msg_t m;
            if (e == FCP_ERR_OK && fcp_msg_from_frame(&f, &m, NULL) == FCP_ERR_OK &&
                fcp_msg_info(m.id)->dir == FCP_DIR_RESPONSE && got < cap) {
                rsp[got++] = m;
            }
        }
        d->hal.host_len = 0;
    }
    return got;
}

/* The valid frames the codec's stream decoder finds in `bytes` (what the device must answer). */
static size_t frames_in(const uint8_t *bytes, size_t n, fcp_frame_t *out, uint8_t (*store)[FCP_MAX_FRAME], size_t cap)
{
    fcp_stream_t s;
    fcp_stream_init(&s);
    size_t k = 0, off = 0;
    for (fcp_err_t e = FCP_ERR_OK; e != FCP_ERR_AGAIN;) {
        size_t used;
        fcp_frame_t f;
        e = fcp_stream_feed(&s, bytes + off, n - off, &used, &f);
        off += used;
        if (e == FCP_ERR_OK && k < cap) {
            memcpy(store[k], f.payload, f.len);
            out[k] = f;
            out[k].payload = store[k];
            k++;
        }
    }
    return k;
}

/* What the device must answer to one valid frame in the neutral state. */
static void check_answer(const fcp_frame_t *f, const fcp_msg_t *r)
{
    const fcp_msg_info_t *mi = fcp_msg_info(f->id);
    EXPECT_EQ(r->seq, f->seq);
    fcp_msg_t m;
    fcp_diag_t dg;
    fcp_err_t e = fcp_msg_from_frame(f, &m, &dg);
    if (e != FCP_ERR_OK) { /* UNKNOWN_ID, BAD_LENGTH, BAD_VALUE: the codec's verdict, with its diagnostics */
        EXPECT(r->id == FCP_MSG_ERROR && r->u.error.error == e && r->u.error.request_id == f->id);
        EXPECT(r->u.error.field == dg.field && r->u.error.detail == dg.detail);
        return;
    }
    if (mi->dir != FCP_DIR_REQUEST) {
        EXPECT(r->id == FCP_MSG_ERROR && r->u.error.error == FCP_ERR_WRONG_DIRECTION);
        return;
    }
    if (!fcp_state_accepts(FCP_STATE_UNHOMED, f->id)) {
        EXPECT(r->id == FCP_MSG_ERROR && r->u.error.error == FCP_ERR_BAD_STATE &&
               r->u.error.detail == FCP_STATE_UNHOMED);
        return;
    }
    uint8_t err = r->id == FCP_MSG_ERROR ? r->u.error.error : 0;
    fcp_cfg_info_t ci;
    switch (f->id) {
    case FCP_MSG_CONFIGURE_AXIS: /* axis 3 does not exist on this board; the rest is device limits */
        EXPECT(m.u.configure_axis.axis < 3 ? (r->id == FCP_MSG_ACK || err == FCP_ERR_BAD_VALUE)
                                           : err == FCP_ERR_BAD_VALUE);
        break;
    case FCP_MSG_HOME:
        EXPECT((m.u.home.axis_mask & 8) ? err == FCP_ERR_AXIS_UNCONFIGURED : r->id == FCP_MSG_ACK);
        break;
    case FCP_MSG_SET_AUX:
        EXPECT((m.u.set_aux.mask & 0xF0) ? err == FCP_ERR_BAD_VALUE : r->id == FCP_MSG_AUX_STATE);
        break;
    case FCP_MSG_CONFIG_READ:
        EXPECT(fcp_cfg_lookup(m.u.config_read.key, &ci) ? r->id == FCP_MSG_CONFIG_VALUE : err == FCP_ERR_UNKNOWN_KEY);
        break;
    case FCP_MSG_CONFIG_WRITE:
        if (!fcp_cfg_lookup(m.u.config_write.key, &ci)) {
            EXPECT(err == FCP_ERR_UNKNOWN_KEY);
        } else if (m.u.config_write.value < ci.min || m.u.config_write.value > ci.max) {
            EXPECT(err == FCP_ERR_BAD_VALUE);
        } else {
            EXPECT(r->id == FCP_MSG_CONFIG_VALUE || err == FCP_ERR_BAD_VALUE);
        }
        break;
    default:
        EXPECT_EQ(r->id, mi->reply);
        if (r->id == FCP_MSG_ACK) {
            EXPECT_EQ(r->u.ack.request_id, f->id);
        }
        break;
    }
}

/* One vector line (any file): the device answers exactly the valid frames in it, then still works. */
static unsigned g_answered;
static void run_vector(const char *hex)
{
    static uint8_t bytes[4096];
    static uint8_t store[16][FCP_MAX_FRAME];
    fcp_frame_t frames[16];
    fcp_msg_t rsp[32];
    size_t n = unhex(hex, bytes, sizeof bytes);
    size_t want = frames_in(bytes, n, frames, store, 16);
    struct tdev *d = neutral();
    size_t got = exchange(d, bytes, n, rsp, 32);
    EXPECT_EQ(got, want);
    for (size_t i = 0; i < want && i < got; i++) {
        check_answer(&frames[i], &rsp[i]);
    }
    g_answered += (unsigned)got;
    /* a partial frame must not block the link: a valid request afterwards is answered (it resynchronises) */
    if (d->hal.resets == 0 && d->hal.bootloaders == 0) {
        fcp_msg_t req, r;
        fcp_msg_init(&req, FCP_MSG_GET_STATUS, 0);
        uint8_t id = tdev_request_retry(d, &req, &r);
        EXPECT_EQ(id, FCP_MSG_STATUS_RSP);
        if (id != FCP_MSG_STATUS_RSP) {
            fprintf(stderr, "  after vector %.60s\n", hex);
        }
    } else {
        EXPECT(d->hal.resets + d->hal.bootloaders == 1); /* REBOOT / DETACH ran, once */
    }
    tdev_free(d);
}

static void test_vectors(void)
{
    const char *files[] = {"messages.txt", "malformed.txt", "stream.txt"};
    unsigned lines = 0;
    for (unsigned i = 0; i < 3; i++) {
        char path[1024], line[8192], hex[8000];
        snprintf(path, sizeof path, "%s/%s", g_vectors, files[i]);
        FILE *fp = fopen(path, "r");
        EXPECT(fp != NULL);
        if (fp == NULL) {
            continue;
        }
        while (fgets(line, sizeof line, fp)) {
            if (line[0] == '#' || !token(line, "hex", hex, sizeof hex)) {
                continue;
            }
            run_vector(hex);
            lines++;
        }
        fclose(fp);
    }
    EXPECT(lines > 150);
    printf("vectors: %u lines, %u answers checked\n", lines, g_answered);
}

/* ---- every request in every state ------------------------------------------------------------------------ */

/* A device in `state` (UNHOMED, IDLE, MOVING, HOMING, FAULT, ESTOP), at rest unless moving/homing. */
static struct tdev *in_state(uint8_t state)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    if (state == FCP_STATE_HOMING) {
        thal_switch(&d->hal, 0, 0, -1000000, true, 0); /* far away: the seek takes long */
        EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    }
    for (uint8_t a = 0; a < 3; a++) {
        fcp_configure_axis_msg_t m;
        tdev_axis_defaults(&m, a);
        if (state == FCP_STATE_HOMING && a == 0) {
            m.flags = FCP_AXIS_FLAG_LIMITS_FITTED;
        }
        EXPECT_EQ(tdev_configure(d, a, &m), FCP_MSG_ACK);
    }
    if (state != FCP_STATE_UNHOMED) {
        EXPECT_EQ(tdev_home(d, 7), FCP_MSG_ACK);
        if (state != FCP_STATE_HOMING) {
            EXPECT(tdev_run_idle(d, 1000000));
        }
    }
    if (state == FCP_STATE_MOVING) {
        int32_t tgt[4] = {300000, 300000, 0, 0};
        EXPECT_EQ(tdev_move(d, 1, 3, tgt), FCP_MSG_MOVE_QUEUED);
        tdev_run(d, 100000);
    } else if (state == FCP_STATE_FAULT) {
        fcp_msg_t req;
        fcp_msg_init(&req, FCP_MSG_HEARTBEAT, 0);
        req.u.heartbeat.timeout_ms = 5;
        EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ACK);
        tdev_run(d, 20000);
        req.u.heartbeat.timeout_ms = 0;
        EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ACK);
        EXPECT(tdev_run_idle(d, 1000000));
    } else if (state == FCP_STATE_ESTOP) {
        EXPECT_EQ(tdev_simple(d, FCP_MSG_ESTOP), FCP_MSG_ACK);
    }
    EXPECT_EQ(fw_core_state(&d->core), state);
    tdev_clear_events(d);
    return d;
}

/* A valid instance of request `id` with harmless values. */
static void sample_request(uint8_t id, fcp_msg_t *m)
{
    fcp_msg_init(m, id, 0);
    switch (id) {
    case FCP_MSG_IDENTIFY:
        m->u.identify.host_major = FCP_PROTO_MAJOR;
        break;
    case FCP_MSG_CONFIGURE_AXIS:
        tdev_axis_defaults(&m->u.configure_axis, 1);
        break;
    case FCP_MSG_HOME:
        m->u.home.axis_mask = 2;
        break;
    case FCP_MSG_MOVE:
        m->u.move.axis_mask = 4;
        m->u.move.target_um[2] = 1000;
        break;
    case FCP_MSG_TRIGGER:
        m->u.trigger.width_us = 10;
        m->u.trigger.count = 1;
        break;
    case FCP_MSG_SET_AUX:
        m->u.set_aux.mask = 2;
        m->u.set_aux.value = 2;
        break;
    case FCP_MSG_CONFIG_READ:
        m->u.config_read.key = FCP_CFG_QUEUE_LOW_MARK;
        break;
    case FCP_MSG_CONFIG_WRITE:
        m->u.config_write.key = FCP_CFG_QUEUE_LOW_MARK;
        m->u.config_write.value = 3;
        break;
    case FCP_MSG_REBOOT:
        m->u.reboot.magic = FCP_REBOOT_MAGIC;
        break;
    case FCP_MSG_DETACH:
        m->u.detach.magic = FCP_DETACH_MAGIC;
        break;
    default:
        break;
    }
}

/* The state PROTOCOL.md section 5 says a request accepted in `s` leads to (right after its response). */
static uint8_t next_state(uint8_t s, uint8_t id)
{
    switch (id) {
    case FCP_MSG_CONFIGURE_AXIS:
        return s == FCP_STATE_IDLE ? FCP_STATE_UNHOMED : s;
    case FCP_MSG_HOME:
        return s; /* axis 1 has no switches: homed within the request, HOMING and back */
    case FCP_MSG_MOVE:
        return FCP_STATE_MOVING;
    case FCP_MSG_STOP:
        return s == FCP_STATE_HOMING ? FCP_STATE_UNHOMED : s; /* MOVING: decelerating, then IDLE */
    case FCP_MSG_ESTOP:
        return FCP_STATE_ESTOP;
    case FCP_MSG_CLEAR_FAULT:
        return FCP_STATE_UNHOMED;
    default:
        return s;
    }
}

static void test_every_state(void)
{
    const uint8_t states[] = {FCP_STATE_UNHOMED, FCP_STATE_IDLE,  FCP_STATE_MOVING,
                              FCP_STATE_HOMING,  FCP_STATE_FAULT, FCP_STATE_ESTOP};
    unsigned pairs = 0;
    for (size_t si = 0; si < sizeof states; si++) {
        for (size_t k = 0; k < fcp_msg_info_count(); k++) {
            const fcp_msg_info_t *mi = fcp_msg_info_at(k);
            if (mi->dir != FCP_DIR_REQUEST) {
                continue;
            }
            uint8_t s = states[si];
            struct tdev *d = in_state(s);
            fcp_msg_t req, rsp;
            sample_request(mi->id, &req);
            uint64_t steps = d->hal.steps_total;
            uint8_t id = tdev_request(d, &req, &rsp);
            pairs++;
            if (!fcp_state_accepts((fcp_state_t)s, mi->id)) {
                EXPECT(id == FCP_MSG_ERROR && rsp.u.error.error == FCP_ERR_BAD_STATE && rsp.u.error.detail == s);
                EXPECT_EQ(rsp.u.error.state, s);
                EXPECT_EQ(fw_core_state(&d->core), s);
                EXPECT_EQ(d->hal.resets + d->hal.bootloaders, 0);
                if (s != FCP_STATE_MOVING && s != FCP_STATE_HOMING) {
                    EXPECT_EQ(d->hal.steps_total, steps);
                }
            } else {
                if (id != mi->reply) {
                    fprintf(stderr, "state %s request %s: got %s\n", fcp_state_name((fcp_state_t)s), mi->name,
                            id == FCP_MSG_ERROR ? fcp_err_name((fcp_err_t)rsp.u.error.error) : "?");
                }
                EXPECT_EQ(id, mi->reply);
                uint8_t want = next_state(s, mi->id);
                if (id == FCP_MSG_ACK) {
                    EXPECT_EQ(rsp.u.ack.state, want);
                }
                if (mi->id != FCP_MSG_REBOOT && mi->id != FCP_MSG_DETACH) {
                    EXPECT_EQ(fw_core_state(&d->core), want);
                }
                if (mi->id == FCP_MSG_REBOOT) {
                    EXPECT_EQ(d->hal.resets, 1);
                }
                if (mi->id == FCP_MSG_DETACH) {
                    EXPECT_EQ(d->hal.bootloaders, 1);
                }
                if (want != s || mi->id == FCP_MSG_HOME) { /* announced by STATE_CHANGED, after the response */
                    const fcp_msg_t *sc = tdev_event(d, FCP_MSG_STATE_CHANGED, 0);
                    uint8_t via = mi->id == FCP_MSG_HOME ? FCP_STATE_HOMING : want;
                    EXPECT(sc && sc->u.state_changed.old_state == s && sc->u.state_changed.new_state == via);
                }
            }
            tdev_free(d);
        }
    }
    EXPECT_EQ(pairs, 6u * 18u);
}

/* The frame of MOVE seq 700, move 5, axis 0 to target_um. */
static size_t move_frame(int32_t target_um, uint8_t *frame)
{
    fcp_msg_t req;
    size_t len = 0;
    fcp_msg_init(&req, FCP_MSG_MOVE, 700);
    req.u.move.move_id = 5;
    req.u.move.axis_mask = 1;
    req.u.move.target_um[0] = target_um;
    EXPECT_ERR(fcp_msg_encode(&req, frame, FCP_MAX_FRAME, &len, NULL), FCP_ERR_OK);
    return len;
}

/* Retransmissions are answered from the cache and not executed twice; IDENTIFY starts a new session. */
static void test_duplicates(void)
{
    struct tdev *d = in_state(FCP_STATE_IDLE);
    fcp_msg_t req, rsp[4];
    uint8_t frame[FCP_MAX_FRAME], first[FCP_MAX_FRAME], again[FCP_MAX_FRAME];
    size_t len = move_frame(5000, frame);
    EXPECT_EQ(exchange(d, frame, len, rsp, 4), 1);
    EXPECT(rsp[0].id == FCP_MSG_MOVE_QUEUED && rsp[0].u.move_queued.queue_depth == 0);
    thal_send(&d->hal, frame, len); /* the host did not see the answer: same bytes again */
    thal_run(&d->hal, d->hal.poll_ticks * 3);
    memcpy(again, d->hal.host, d->hal.host_len < sizeof again ? d->hal.host_len : sizeof again);
    size_t again_len = d->hal.host_len;
    d->hal.host_len = 0;
    /* byte for byte the first answer (re-encode it to compare) */
    size_t first_len;
    EXPECT_ERR(fcp_msg_encode(&rsp[0], first, sizeof first, &first_len, NULL), FCP_ERR_OK);
    EXPECT(again_len >= first_len && memcmp(again, first, first_len) == 0);
    EXPECT_EQ(d->core.mo.q_count, 0); /* not queued a second time */
    EXPECT(tdev_run_idle(d, 10000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_MOVE_DONE), 1);
    EXPECT_EQ(d->hal.pos[0], 400);
    EXPECT_EQ(d->core.link.server.replayed, 1);
    /* same seq, different content: a new request */
    len = move_frame(6000, frame);
    EXPECT_EQ(exchange(d, frame, len, rsp, 4), 1);
    EXPECT(tdev_run_idle(d, 10000000));
    EXPECT_EQ(d->hal.pos[0], 480);
    /* IDENTIFY clears the cache: the first frame runs again */
    fcp_msg_init(&req, FCP_MSG_IDENTIFY, 701);
    req.u.identify.host_major = FCP_PROTO_MAJOR;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_IDENTIFY_RSP);
    len = move_frame(5000, frame);
    EXPECT_EQ(exchange(d, frame, len, rsp, 4), 1);
    EXPECT(tdev_run_idle(d, 10000000));
    EXPECT_EQ(d->hal.pos[0], 400);
    tdev_free(d);
}

/* IDENTIFY_RSP describes the board; events keep their own sequence; an undrained link drops the oldest event. */
static void test_identify_and_events(void)
{
    struct tdev *d = in_state(FCP_STATE_IDLE);
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_IDENTIFY, 0);
    EXPECT_EQ(tdev_request(d, &req, &rsp), FCP_MSG_IDENTIFY_RSP);
    EXPECT_EQ(rsp.u.identify_rsp.proto_major, FCP_PROTO_MAJOR);
    EXPECT_EQ(rsp.u.identify_rsp.axis_count, 3);
    EXPECT_EQ(rsp.u.identify_rsp.queue_capacity, MOTION_QUEUE);
    EXPECT_EQ(rsp.u.identify_rsp.build_id, 0x7e57b11du);
    EXPECT_EQ(rsp.u.identify_rsp.board_uid[2], 3);
    EXPECT_EQ(rsp.u.identify_rsp.capabilities, FCP_CAP_CAMERA_TRIGGER | FCP_CAP_AUX_OUTPUTS | FCP_CAP_INTERLOCK_INPUT |
                                                   FCP_CAP_PERSISTENT_CONFIG | FCP_CAP_DFU_DETACH);
    /* the host stops reading: 40 trigger pulses raise 40 events; the queue keeps the newest, the seq shows the gap */
    fcp_msg_init(&req, FCP_MSG_TRIGGER, 0);
    req.u.trigger.width_us = 100;
    req.u.trigger.count = 40;
    req.u.trigger.interval_us = 1000;
    tdev_clear_events(d);
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ACK);
    uint16_t seq0 = d->core.link.server.event_seq;
    d->hal.host_len = THAL_HOST_BUF; /* the IN pipe is not drained: link_tx accepts nothing during the burst */
    thal_run(&d->hal, thal_us(&d->hal, 60000));
    EXPECT(d->core.link.tx_head - d->core.link.tx_tail <= LINK_TX_SIZE);
    d->hal.host_len = 0;
    EXPECT(tdev_run_idle(d, 1000000));
    size_t n = tdev_count(d, FCP_MSG_TRIGGER_FIRED);
    EXPECT(n >= 16 && n <= 40);
    EXPECT_EQ(d->core.link.server.event_seq - seq0, 40);
    const fcp_msg_t *last = tdev_event(d, FCP_MSG_TRIGGER_FIRED, n - 1);
    EXPECT(last && last->u.trigger_fired.index == 39); /* the newest survived */
    EXPECT_EQ(d->core.link.events_dropped + n, 40);
    tdev_free(d);
}

/* PROTOCOL.md 2.3 rule 5: on USB and the socket a frame split across two transfers is one frame however long the
 * pause between them; only a UART port (HAL_FLAG_UART_LINK) discards a partial frame after 100 ms of silence. */
static bool split_request_answered(bool uart, uint64_t pause_us)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    if (uart) {
        d->hal.ops.flags |= HAL_FLAG_UART_LINK;
    }
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_GET_STATUS, 77);
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = 0;
    EXPECT_EQ(fcp_msg_encode(&req, frame, sizeof frame, &len, NULL), FCP_ERR_OK);
    d->have_rsp = false;
    tdev_send_raw(d, frame, 5);
    tdev_run(d, pause_us);
    tdev_send_raw(d, frame + 5, len - 5);
    tdev_run(d, 10000);
    bool answered = d->have_rsp && d->rsp.id == FCP_MSG_STATUS_RSP && d->rsp.seq == 77;
    tdev_free(d);
    return answered;
}

static void test_split_frames(void)
{
    EXPECT(split_request_answered(false, 10000));
    EXPECT(split_request_answered(false, 500000)); /* USB/TCP: no timeout */
    EXPECT(split_request_answered(true, 10000));
    EXPECT(!split_request_answered(true, 500000)); /* UART: stale partial frame discarded */
}

int main(int argc, char **argv)
{
    if (argc > 1) {
        g_vectors = argv[1];
    }
    test_vectors();
    test_every_state();
    test_duplicates();
    test_identify_and_events();
    test_split_frames();
    TEST_DONE();
}
