/* Reliability: server dispatch and client retransmission over a lossy in-memory link; duplicates never re-execute.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fcproto/client.h"
#include "fcproto/server.h"
#include "fill.h"

typedef struct device {
    uint8_t state;
    uint8_t queue_depth, queue_cap;
    unsigned executed[256];
} device_t;

static void dev_status(void *ctx, fcp_server_status_t *st)
{
    device_t *d = ctx;
    st->state = d->state;
    st->queue_depth = d->queue_depth;
    st->queue_free = (uint8_t)(d->queue_cap - d->queue_depth);
}

static fcp_err_t dev_handle(void *ctx, const fcp_msg_t *req, fcp_msg_t *rsp, fcp_diag_t *diag)
{
    device_t *d = ctx;
    d->executed[req->id]++;
    switch (req->id) {
    case FCP_MSG_MOVE:
        if (d->queue_depth == d->queue_cap) {
            return FCP_ERR_QUEUE_FULL;
        }
        d->queue_depth++;
        d->state = FCP_STATE_MOVING;
        rsp->u.move_queued.move_id = req->u.move.move_id;
        rsp->u.move_queued.queue_depth = d->queue_depth;
        rsp->u.move_queued.queue_free = (uint8_t)(d->queue_cap - d->queue_depth);
        return FCP_ERR_OK;
    case FCP_MSG_CLOCK_QUERY:
        rsp->u.clock.time_us = 123456789u;
        return FCP_ERR_OK;
    case FCP_MSG_GET_AUX:
        rsp->u.aux_state.outputs = 0x10; /* outside FCP_AUX_OUT_*? still in the u8 range: valid */
        return FCP_ERR_OK;
    case FCP_MSG_HOME:
        rsp->id = FCP_MSG_ERROR; /* a handler that builds an invalid response: the server reports INTERNAL */
        rsp->u.error.error = 0;
        return FCP_ERR_OK;
    default:
        (void)diag;
        return FCP_ERR_OK;
    }
}

static void decode_rsp(const uint8_t *f, size_t n, fcp_msg_t *m)
{
    EXPECT_ERR(fcp_msg_decode(f, n, m, NULL, NULL), FCP_ERR_OK);
}

static fcp_err_t send(fcp_server_t *s, const uint8_t *req, size_t n, uint8_t *rsp, size_t *rn)
{
    fcp_frame_t f;
    EXPECT_ERR(fcp_frame_decode(req, n, &f, NULL), FCP_ERR_OK);
    return fcp_server_process(s, &f, rsp, FCP_MAX_FRAME, rn);
}

static void test_duplicates_and_retransmission(void)
{
    device_t dev = {.state = FCP_STATE_IDLE, .queue_cap = 2};
    fcp_server_t srv;
    fcp_server_init(&srv, dev_handle, dev_status, &dev);
    fcp_client_t cli;
    fcp_client_init(&cli, 65534, FCP_LINK_MARGIN_US);

    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    m.u.move.move_id = 7;
    m.u.move.axis_mask = 1;
    m.u.move.target_um[0] = 1000;
    unsigned slot;
    const uint8_t *fr;
    size_t fn, rn, rn2;
    uint8_t rsp[FCP_MAX_FRAME], rsp2[FCP_MAX_FRAME];
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_OK);
    EXPECT_EQ(m.seq, 65534);
    EXPECT_ERR(send(&srv, fr, fn, rsp, &rn), FCP_ERR_OK); /* executed; the response is lost */
    EXPECT_EQ(dev.executed[FCP_MSG_MOVE], 1);
    uint16_t seq;
    EXPECT_ERR(fcp_client_poll(&cli, 10000, &slot, &seq, &fr, &fn), FCP_ERR_AGAIN); /* not due yet */
    uint64_t t = fcp_client_next_deadline(&cli);
    EXPECT_EQ(t, 50000u + FCP_LINK_MARGIN_US);
    EXPECT_ERR(fcp_client_poll(&cli, t, &slot, &seq, &fr, &fn), FCP_ERR_OK);
    EXPECT_EQ(seq, 65534);
    EXPECT_ERR(send(&srv, fr, fn, rsp2, &rn2), FCP_ERR_OK); /* replayed, not executed again */
    EXPECT_EQ(dev.executed[FCP_MSG_MOVE], 1);
    EXPECT_EQ(srv.replayed, 1);
    EXPECT(rn2 == rn && memcmp(rsp, rsp2, rn) == 0);
    decode_rsp(rsp2, rn2, &r);
    EXPECT_EQ(r.id, FCP_MSG_MOVE_QUEUED);
    EXPECT_EQ(r.u.move_queued.queue_depth, 1);
    EXPECT_ERR(fcp_client_match(&cli, &r, &slot), FCP_ERR_OK);
    EXPECT_ERR(fcp_client_match(&cli, &r, &slot), FCP_ERR_AGAIN); /* a late duplicate is ignored */

    /* queue full: the verdict is cached too; a new seq executes again */
    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    m.u.move.axis_mask = 1;
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_OK);
    EXPECT_EQ(m.seq, 65535);
    EXPECT_ERR(send(&srv, fr, fn, rsp, &rn), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, fr, fn, rsp, &rn), FCP_ERR_OK);
    EXPECT_EQ(dev.executed[FCP_MSG_MOVE], 2);
    decode_rsp(rsp, rn, &r);
    EXPECT_ERR(fcp_client_match(&cli, &r, &slot), FCP_ERR_OK);
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_OK);
    EXPECT_EQ(m.seq, 0); /* wrapped */
    EXPECT_ERR(send(&srv, fr, fn, rsp, &rn), FCP_ERR_QUEUE_FULL);
    EXPECT_ERR(send(&srv, fr, fn, rsp2, &rn2), FCP_ERR_OK); /* replay of the cached ERROR */
    EXPECT_EQ(dev.executed[FCP_MSG_MOVE], 3);
    decode_rsp(rsp2, rn2, &r);
    EXPECT_EQ(r.id, FCP_MSG_ERROR);
    EXPECT_EQ(r.u.error.error, FCP_ERR_QUEUE_FULL);
    EXPECT_EQ(r.u.error.request_id, FCP_MSG_MOVE);
    EXPECT_ERR(fcp_client_match(&cli, &r, &slot), FCP_ERR_OK);

    /* IDENTIFY starts a session: the cache is cleared, so the same bytes execute again */
    fcp_msg_init(&m, FCP_MSG_IDENTIFY, 5);
    EXPECT_ERR(fcp_msg_encode(&m, rsp2, sizeof rsp2, &fn, NULL), FCP_ERR_OK);
    uint8_t req[FCP_MAX_FRAME];
    memcpy(req, rsp2, fn);
    EXPECT_ERR(send(&srv, req, fn, rsp, &rn), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, fn, rsp, &rn), FCP_ERR_OK);
    EXPECT_EQ(dev.executed[FCP_MSG_IDENTIFY], 2);
}

/* A held request (its submitter is still writing the first copy) is neither retransmitted nor timed out; its
 * timeout runs from fcp_client_sent; a stale fcp_client_sent for a slot that moved on changes nothing. */
static void test_hold_until_sent(void)
{
    fcp_client_t cli;
    fcp_client_init(&cli, 100, FCP_LINK_MARGIN_US);
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_GET_STATUS, 0);
    unsigned slot, s2;
    uint16_t seq;
    const uint8_t *fr;
    size_t fn;
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_OK);
    uint64_t per = fcp_client_next_deadline(&cli);
    fcp_client_hold(&cli, slot);
    EXPECT_EQ(fcp_client_next_deadline(&cli), UINT64_MAX);
    EXPECT_ERR(fcp_client_poll(&cli, 100 * per, &s2, &seq, &fr, &fn), FCP_ERR_AGAIN); /* long overdue, still held */
    fcp_client_sent(&cli, slot, (uint16_t)(m.seq + 1u), 5 * per);                     /* another seq: ignored */
    EXPECT_EQ(fcp_client_next_deadline(&cli), UINT64_MAX);
    fcp_client_sent(&cli, slot, m.seq, 5 * per);
    EXPECT_EQ(fcp_client_next_deadline(&cli), 6 * per);
    EXPECT_ERR(fcp_client_poll(&cli, 6 * per - 1, &s2, &seq, &fr, &fn), FCP_ERR_AGAIN);
    EXPECT_ERR(fcp_client_poll(&cli, 6 * per, &s2, &seq, &fr, &fn), FCP_ERR_OK);
    EXPECT_EQ(seq, m.seq);
    fcp_client_sent(&cli, slot, m.seq, 0); /* no longer held: a late call does not restart the timer */
    EXPECT_EQ(fcp_client_next_deadline(&cli), 7 * per);
}

static void test_timeout_and_window(void)
{
    fcp_client_t cli;
    fcp_client_init(&cli, 100, 1000);
    fcp_msg_t m;
    unsigned slot;
    const uint8_t *fr;
    size_t fn;
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        fcp_msg_init(&m, FCP_MSG_GET_STATUS, 0);
        EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_OK);
    }
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_BUSY);
    fcp_msg_init(&m, FCP_MSG_ACK, 0);
    EXPECT_ERR(fcp_client_submit(&cli, &m, 0, &slot, &fr, &fn, NULL), FCP_ERR_WRONG_DIRECTION);
    uint64_t now = 0;
    unsigned retrans = 0, timeouts = 0;
    uint16_t seq;
    for (int step = 0; step < 100; step++) {
        now += 10000;
        fcp_err_t e;
        while ((e = fcp_client_poll(&cli, now, &slot, &seq, &fr, &fn)) != FCP_ERR_AGAIN) {
            if (e == FCP_ERR_OK) {
                retrans++;
            } else if (e == FCP_ERR_TIMEOUT) {
                timeouts++;
            }
        }
    }
    EXPECT_EQ(retrans, FCP_MAX_OUTSTANDING * FCP_MAX_RETRIES);
    EXPECT_EQ(timeouts, FCP_MAX_OUTSTANDING);
    EXPECT(fcp_client_next_deadline(&cli) == UINT64_MAX);
    EXPECT(FCP_REPLAY_DEPTH >= FCP_MAX_OUTSTANDING);
}

static void test_rejections(void)
{
    device_t dev = {.state = FCP_STATE_UNHOMED, .queue_cap = 4};
    fcp_server_t srv;
    fcp_server_init(&srv, dev_handle, dev_status, &dev);
    uint8_t req[FCP_MAX_FRAME], rsp[FCP_MAX_FRAME];
    size_t n, rn;
    fcp_msg_t m, r;

    fcp_msg_init(&m, FCP_MSG_MOVE, 1);
    m.u.move.axis_mask = 1;
    EXPECT_ERR(fcp_msg_encode(&m, req, sizeof req, &n, NULL), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_BAD_STATE);
    decode_rsp(rsp, rn, &r);
    EXPECT_EQ(r.u.error.error, FCP_ERR_BAD_STATE);
    EXPECT_EQ(r.u.error.state, FCP_STATE_UNHOMED);
    EXPECT_EQ(dev.executed[FCP_MSG_MOVE], 0);

    fcp_msg_init(&m, FCP_MSG_ACK, 2);
    m.u.ack.request_id = 1;
    EXPECT_ERR(fcp_msg_encode(&m, req, sizeof req, &n, NULL), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_WRONG_DIRECTION);

    EXPECT_ERR(fcp_frame_encode(0x3E, 3, NULL, 0, req, sizeof req, &n), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_UNKNOWN_ID);
    decode_rsp(rsp, rn, &r);
    EXPECT_EQ(r.u.error.request_id, 0x3E);

    const uint8_t bad_mask[1] = {0};
    EXPECT_ERR(fcp_frame_encode(FCP_MSG_HOME, 4, bad_mask, 1, req, sizeof req, &n), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_BAD_VALUE);
    decode_rsp(rsp, rn, &r);
    EXPECT_EQ(r.u.error.field, 0);
    EXPECT_EQ(r.u.error.detail, 1);

    fcp_msg_init(&m, FCP_MSG_HOME, 5);
    m.u.home.axis_mask = 1;
    EXPECT_ERR(fcp_msg_encode(&m, req, sizeof req, &n, NULL), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_INTERNAL);

    fcp_msg_init(&m, FCP_MSG_ESTOP, 6);
    EXPECT_ERR(fcp_msg_encode(&m, req, sizeof req, &n, NULL), FCP_ERR_OK);
    EXPECT_ERR(send(&srv, req, n, rsp, &rn), FCP_ERR_OK);
    decode_rsp(rsp, rn, &r);
    EXPECT_EQ(r.id, FCP_MSG_ACK);
    EXPECT_EQ(r.u.ack.request_id, FCP_MSG_ESTOP);
    EXPECT_EQ(r.u.ack.queue_free, 4);
}

/* The acceptance table as the server applies it, against expectations written down independently. */
static void test_acceptance(void)
{
    for (unsigned st = 0; st < FCP_STATE_COUNT_; st++) {
        EXPECT(fcp_state_accepts((fcp_state_t)st, FCP_MSG_ESTOP));
        EXPECT(fcp_state_accepts((fcp_state_t)st, FCP_MSG_GET_STATUS));
        EXPECT(fcp_state_accepts((fcp_state_t)st, FCP_MSG_IDENTIFY));
        EXPECT_EQ(fcp_state_accepts((fcp_state_t)st, FCP_MSG_MOVE), st == FCP_STATE_IDLE || st == FCP_STATE_MOVING);
        EXPECT_EQ(fcp_state_accepts((fcp_state_t)st, FCP_MSG_CLEAR_FAULT),
                  st == FCP_STATE_FAULT || st == FCP_STATE_ESTOP);
        EXPECT_EQ(fcp_state_accepts((fcp_state_t)st, FCP_MSG_HOME), st == FCP_STATE_UNHOMED || st == FCP_STATE_IDLE);
        EXPECT(!fcp_state_accepts((fcp_state_t)st, FCP_MSG_ACK));
        for (size_t i = 0; i < fcp_msg_info_count(); i++) { /* the server refuses exactly what the table refuses */
            const fcp_msg_info_t *mi = fcp_msg_info_at(i);
            if (mi->dir != FCP_DIR_REQUEST) {
                continue;
            }
            device_t dev = {.state = (uint8_t)st, .queue_cap = 4};
            fcp_server_t srv;
            fcp_server_init(&srv, dev_handle, dev_status, &dev);
            uint8_t payload[FCP_MAX_PAYLOAD] = {0}, req[FCP_MAX_FRAME], rsp[FCP_MAX_FRAME];
            fcp_msg_t m;
            uint64_t rng = i;
            EXPECT(fcp_fill_random_valid(mi, &rng, payload, &m));
            size_t n, rn;
            EXPECT_ERR(fcp_frame_encode(mi->id, 1, payload, mi->payload_len, req, sizeof req, &n), FCP_ERR_OK);
            fcp_err_t e = send(&srv, req, n, rsp, &rn);
            EXPECT_EQ(e == FCP_ERR_BAD_STATE, !fcp_state_accepts((fcp_state_t)st, mi->id));
        }
    }
    EXPECT(!fcp_state_accepts(FCP_STATE_COUNT_, FCP_MSG_ESTOP));
}

static void test_events(void)
{
    device_t dev = {0};
    fcp_server_t srv;
    fcp_server_init(&srv, dev_handle, dev_status, &dev);
    fcp_client_t cli;
    fcp_client_init(&cli, 0, 0);
    uint8_t out[FCP_MAX_FRAME];
    size_t n;
    fcp_msg_t ev, r;
    for (int i = 0; i < 5; i++) {
        fcp_msg_init(&ev, FCP_MSG_QUEUE_LOW, 999);
        ev.u.queue_low.queue_free = 3;
        EXPECT_ERR(fcp_server_event(&srv, &ev, out, sizeof out, &n), FCP_ERR_OK);
        EXPECT_EQ(ev.seq, i);
        decode_rsp(out, n, &r);
        if (i != 3) {
            EXPECT_EQ(fcp_client_event(&cli, r.seq), i == 4 ? 1 : 0); /* event 3 is lost */
        }
    }
    EXPECT_EQ(cli.events_lost, 1);
    fcp_msg_init(&ev, FCP_MSG_ACK, 0);
    EXPECT_ERR(fcp_server_event(&srv, &ev, out, sizeof out, &n), FCP_ERR_WRONG_DIRECTION);
}

int main(void)
{
    test_duplicates_and_retransmission();
    test_hold_until_sent();
    test_timeout_and_window();
    test_rejections();
    test_acceptance();
    test_events();
    TEST_DONE();
}
