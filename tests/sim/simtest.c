/* simtest: the protocol host used by the simulator tests (frames in and out through the in-process USB API).
 * SPDX-License-Identifier: MIT */
#include "simtest.h"

#include <string.h>

int simtest_failures = 0;

int sh_open(struct simhost *h, const struct fcsim_config *cfg)
{
    memset(h, 0, sizeof *h);
    fcp_stream_init(&h->rx);
    h->seq = 1;
    return fcsim_create(cfg, &h->sim);
}

void sh_close(struct simhost *h)
{
    fcsim_destroy(h->sim);
    h->sim = NULL;
}

static void take_frame(struct simhost *h, const fcp_frame_t *f)
{
    fcp_msg_t m;
    fcp_diag_t d;
    if (fcp_msg_from_frame(f, &m, &d) != FCP_ERR_OK) {
        h->bad_frames++;
        return;
    }
    const fcp_msg_info_t *info = fcp_msg_info(m.id);
    if (info && info->dir == FCP_DIR_EVENT) {
        if (h->n_events < SH_EVENTS) {
            h->event_at_us[h->n_events] = fcsim_now_us(h->sim);
            h->events[h->n_events++] = m;
        }
    } else {
        h->last_rsp = m;
        h->have_rsp = true;
    }
}

void sh_pump(struct simhost *h, uint64_t max_us)
{
    uint8_t buf[512];
    bool ran = false;
    for (;;) {
        int n = fcsim_bulk_in(h->sim, buf, sizeof buf);
        if (n == FC_ERR_AGAIN) {
            if (ran || fcsim_run(h->sim, max_us) != FC_OK) {
                return; /* let it run once, then take what came */
            }
            ran = true;
            continue;
        }
        if (n == FC_ERR_NO_DEVICE) { /* gone (rebooting, unplugged): time still passes for the device */
            (void)fcsim_run(h->sim, max_us);
            return;
        }
        if (n < 0) {
            return;
        }
        size_t off = 0;
        for (fcp_err_t e = FCP_ERR_OK; e != FCP_ERR_AGAIN;) { /* until AGAIN (fcproto/stream.h) */
            size_t used = 0;
            fcp_frame_t f;
            e = fcp_stream_feed(&h->rx, buf + off, (size_t)n - off, &used, &f);
            off += used;
            if (e == FCP_ERR_OK) {
                take_frame(h, &f);
            } else if (e != FCP_ERR_AGAIN) {
                h->bad_frames++;
            }
        }
    }
}

int sh_call(struct simhost *h, fcp_msg_t *req, fcp_msg_t *rsp)
{
    uint8_t frame[FCP_MAX_FRAME];
    size_t n = 0;
    fcp_diag_t d;
    req->seq = h->seq++;
    if (fcp_msg_encode(req, frame, sizeof frame, &n, &d) != FCP_ERR_OK) {
        return -1;
    }
    if (fcsim_bulk_out(h->sim, frame, n) != (int)n) {
        return -1;
    }
    h->have_rsp = false;
    for (int i = 0; i < 200 && !(h->have_rsp && h->last_rsp.seq == req->seq); i++) {
        sh_pump(h, 10000);
    }
    if (!h->have_rsp || h->last_rsp.seq != req->seq) {
        return -1;
    }
    if (rsp) {
        *rsp = h->last_rsp;
    }
    return h->last_rsp.id;
}

bool sh_wait_event(struct simhost *h, uint8_t id, uint64_t max_us, fcp_msg_t *ev, uint64_t *at_us)
{
    uint64_t start = fcsim_now_us(h->sim);
    for (;;) {
        for (size_t i = 0; i < h->n_events; i++) {
            if (h->events[i].id != id) {
                continue;
            }
            if (ev) {
                *ev = h->events[i];
            }
            if (at_us) {
                *at_us = h->event_at_us[i];
            }
            memmove(&h->events[i], &h->events[i + 1], (h->n_events - i - 1) * sizeof h->events[0]);
            memmove(&h->event_at_us[i], &h->event_at_us[i + 1], (h->n_events - i - 1) * sizeof h->event_at_us[0]);
            h->n_events--;
            return true;
        }
        uint64_t now = fcsim_now_us(h->sim);
        if (now - start >= max_us) {
            return false;
        }
        size_t before = h->n_events;
        sh_pump(h, max_us - (now - start));
        if (h->n_events == before && fcsim_now_us(h->sim) == now) {
            /* idle and nothing came: let time pass explicitly (watchdogs, timeouts) */
            uint64_t step = max_us - (now - start) < 1000 ? max_us - (now - start) : 1000;
            if (fcsim_advance(h->sim, step) != FC_OK) {
                return false;
            }
        }
    }
}

void sh_clear_events(struct simhost *h)
{
    h->n_events = 0;
}

bool sh_identify(struct simhost *h, fcp_msg_t *rsp)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_IDENTIFY, 0);
    m.u.identify.host_major = FCP_PROTO_MAJOR;
    m.u.identify.host_minor = FCP_PROTO_MINOR;
    return sh_call(h, &m, rsp) == FCP_MSG_IDENTIFY_RSP;
}

bool sh_configure(struct simhost *h, unsigned axis, uint32_t settle_us)
{
    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_CONFIGURE_AXIS, 0);
    fcp_configure_axis_msg_t *c = &m.u.configure_axis;
    c->axis = (uint8_t)axis;
    c->flags = FCP_AXIS_FLAG_LIMITS_FITTED;
    c->steps_per_mm_milli = 80000;
    c->travel_min_um = 0;
    c->travel_max_um = 290000;
    c->max_velocity_um_s = 100000;
    c->max_accel_um_s2 = 1000000;
    c->home_fast_um_s = 20000;
    c->home_slow_um_s = 2000;
    c->home_backoff_um = 2000;
    c->home_position_um = 0;
    c->backlash_um = 0;
    c->settle_us = settle_us;
    int id = sh_call(h, &m, &r);
    if (id != FCP_MSG_ACK) {
        fprintf(stderr, "configure axis %u: response 0x%02x error %u field %u detail %d\n", axis, (unsigned)id,
                id == FCP_MSG_ERROR ? r.u.error.error : 0, id == FCP_MSG_ERROR ? r.u.error.field : 0,
                id == FCP_MSG_ERROR ? (int)r.u.error.detail : 0);
    }
    return id == FCP_MSG_ACK;
}

bool sh_home(struct simhost *h, uint8_t mask)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HOME, 0);
    m.u.home.axis_mask = mask;
    if (sh_call(h, &m, NULL) != FCP_MSG_ACK) {
        return false;
    }
    for (unsigned a = 0; a < 4; a++) {
        if (!(mask & (1u << a))) {
            continue;
        }
        fcp_msg_t ev;
        if (!sh_wait_event(h, FCP_MSG_HOMED, 60000000, &ev, NULL) || ev.u.homed.axis != a || ev.u.homed.result != 0) {
            return false;
        }
    }
    return true;
}

bool sh_move(struct simhost *h, uint16_t id, uint8_t mask, const int32_t target_um[4], uint16_t trig_count,
             uint32_t trig_width_us, uint32_t trig_interval_us)
{
    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    fcp_move_msg_t *mv = &m.u.move;
    mv->move_id = id;
    mv->axis_mask = mask;
    mv->flags = trig_count ? FCP_MOVE_FLAG_TRIGGER : 0;
    for (unsigned a = 0; a < 4; a++) {
        mv->target_um[a] = target_um[a];
    }
    mv->trigger_count = trig_count;
    mv->trigger_width_us = trig_width_us;
    mv->trigger_interval_us = trig_interval_us;
    int rid = sh_call(h, &m, &r);
    if (rid != FCP_MSG_MOVE_QUEUED && rid == FCP_MSG_ERROR) {
        fprintf(stderr, "move %u: error %u field %u detail %d\n", id, r.u.error.error, r.u.error.field,
                (int)r.u.error.detail);
    }
    return rid == FCP_MSG_MOVE_QUEUED;
}

bool sh_status(struct simhost *h, fcp_status_rsp_msg_t *st)
{
    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_GET_STATUS, 0);
    if (sh_call(h, &m, &r) != FCP_MSG_STATUS_RSP) {
        return false;
    }
    *st = r.u.status_rsp;
    return true;
}

double sh_head_mm(struct simhost *h, unsigned axis)
{
    struct fcsim_axis_state a;
    if (fcsim_axis(h->sim, axis, &a) != FC_OK) {
        return -1e9;
    }
    return a.mm;
}

int simtest_result(const char *name)
{
    if (simtest_failures) {
        fprintf(stderr, "%s: %d check(s) failed\n", name, simtest_failures);
    } else {
        printf("%s: all checks passed\n", name);
    }
    return simtest_failures ? 1 : 0;
}
