/* Moves through the whole core (requests in, step pulses out): exact step counts, timing against the analytic
 * trapezoid, step rate never above the limit, per-move caps, backlash approach direction, soft limits, the
 * motion queue with QUEUE_FULL and QUEUE_LOW, STOP, settle then trigger pulses with device timestamps.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "fwcore/config_fields.h"
#include "motion_check.h"
#include "tdev.h"

#define HZ 96000000u

static uint64_t g_rng = 88172645463325252ull;
static uint64_t rnd(uint64_t n)
{
    return mc_rand(&g_rng, n);
}

/* A 3-axis device, axes configured with different mechanics and homed (no switches: home = here). */
static struct tdev *setup(uint32_t hz, fcp_configure_axis_msg_t ax[3])
{
    struct tdev *d = tdev_new(3, hz, 4000000);
    for (uint8_t a = 0; a < 3; a++) {
        tdev_axis_defaults(&ax[a], a);
        ax[a].steps_per_mm_milli = 80000u + 53125u * a; /* 80, 133.125, 186.25 steps/mm */
        ax[a].max_velocity_um_s = 100000u - 30000u * a; /* 100, 70, 40 mm/s */
        ax[a].max_accel_um_s2 = 1000000u + 700000u * a;
        EXPECT_EQ(tdev_configure(d, a, &ax[a]), FCP_MSG_ACK);
    }
    EXPECT_EQ(tdev_home(d, 7), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 1000000));
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    return d;
}

/* Position of axis a in steps as the firmware converts um. */
static int64_t steps_of(const fcp_configure_axis_msg_t *ax, int32_t um)
{
    int64_t p = (int64_t)um * ax->steps_per_mm_milli;
    return (p >= 0 ? p + 500000 : p - 500000) / 1000000;
}

static uint8_t move_req(struct tdev *d, const fcp_move_msg_t *m, fcp_msg_t *rsp)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_MOVE, 0);
    req.u.move = *m;
    return tdev_request(d, &req, rsp);
}

/* Random moves with random caps: per axis, count, analytic timing and the rate limit. */
static void test_random_moves(uint32_t hz, int moves)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(hz, ax);
    long double worst = 0, worst_line = 0;
    for (int i = 0; i < moves; i++) {
        fcp_move_msg_t m;
        memset(&m, 0, sizeof m);
        m.move_id = (uint16_t)i;
        m.axis_mask = (uint8_t)(1 + rnd(7));
        for (unsigned a = 0; a < 3; a++) {
            m.target_um[a] = (int32_t)rnd(300001);
        }
        if (rnd(3) == 0) {
            m.max_velocity_um_s = (uint32_t)(1000 + rnd(100000));
        }
        if (rnd(3) == 0) {
            m.max_accel_um_s2 = (uint32_t)(20000 + rnd(2000000));
        }
        int64_t before[3];
        uint32_t dist[4] = {0}, lim_v[4] = {0}, lim_a[4] = {0};
        uint64_t spm[4] = {0};
        for (unsigned a = 0; a < 3; a++) {
            before[a] = d->hal.pos[a];
            int64_t want = (m.axis_mask & (1u << a)) ? steps_of(&ax[a], m.target_um[a]) : before[a];
            dist[a] = (uint32_t)(want > before[a] ? want - before[a] : before[a] - want);
            lim_v[a] = ax[a].max_velocity_um_s;
            lim_a[a] = ax[a].max_accel_um_s2;
            if (m.max_velocity_um_s && m.max_velocity_um_s < lim_v[a]) {
                lim_v[a] = m.max_velocity_um_s;
            }
            if (m.max_accel_um_s2 && m.max_accel_um_s2 < lim_a[a]) {
                lim_a[a] = m.max_accel_um_s2;
            }
            spm[a] = ax[a].steps_per_mm_milli;
        }
        struct mc_axis line[4];
        mc_line(line, hz, dist, spm, lim_v, lim_a);
        size_t from = d->hal.log_len;
        EXPECT_EQ(move_req(d, &m, NULL), FCP_MSG_MOVE_QUEUED);
        EXPECT(tdev_run_idle(d, 60000000));
        EXPECT_EQ(tdev_count(d, FCP_MSG_MOVE_DONE), 1);
        const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
        EXPECT(done && done->u.move_done.result == FCP_MOVE_REACHED && done->u.move_done.move_id == m.move_id);
        uint64_t first = 0, last = 0;
        for (unsigned a = 0; a < 3; a++) {
            int64_t want = (m.axis_mask & (1u << a)) ? steps_of(&ax[a], m.target_um[a]) : before[a];
            EXPECT_EQ(d->hal.pos[a], want); /* exact step count */
            struct mc_result r = mc_check(&d->hal, from, d->hal.log_len, a, &line[a]);
            EXPECT_EQ(r.net, want - before[a]);
            EXPECT_EQ(r.steps, dist[a]); /* never a step back and forth */
            if (r.steps > 1) {
                /* never faster than the axis limit or the move's cap: every interval >= f / v */
                EXPECT((long double)r.min_interval * lim_v[a] * spm[a] >= (long double)hz * 1e6L);
                EXPECT(r.worst <= 2.0L); /* within 2 ticks of the closed form */
                worst = r.worst > worst ? r.worst : worst;
            }
            if (r.steps > 0) {
                first = (first == 0 || r.first < first) ? r.first : first;
                last = r.last > last ? r.last : last;
                /* every axis starts at the common origin and ends at the common end (straight line) */
                long double t0 = (long double)r.first - mc_time(&line[a], hz, dist[a], 1);
                long double tend = (long double)r.last - mc_time(&line[a], hz, dist[a], dist[a]);
                EXPECT(fabsl(t0 - tend) <= 3.0L);
            }
        }
        long double dev = mc_line_deviation(&d->hal, from, d->hal.log_len, dist);
        EXPECT(dev <= 1.5L);
        worst_line = dev > worst_line ? dev : worst_line;
        tdev_clear_events(d);
        d->hal.log_len = 0;
    }
    EXPECT(d->hal.max_arm_ahead <= (1u << 30));
    EXPECT(worst <= 2.0L);
    printf("random moves at %u Hz: worst timing error %.2Lf ticks, worst line deviation %.2Lf steps\n", hz, worst,
           worst_line);
    tdev_free(d);
}

/* A 3-axis diagonal: axes start together, end together and stay on the line. */
static void test_common_start(void)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(HZ, ax);
    int32_t tgt[4] = {100000, 80000, 60000, 0};
    EXPECT_EQ(tdev_move(d, 1, 7, tgt), FCP_MSG_MOVE_QUEUED);
    EXPECT(tdev_run_idle(d, 30000000));
    uint32_t dist[4] = {0};
    uint32_t v[4] = {0}, acc[4] = {0};
    uint64_t spm[4] = {0};
    for (unsigned a = 0; a < 3; a++) {
        dist[a] = (uint32_t)steps_of(&ax[a], tgt[a]);
        v[a] = ax[a].max_velocity_um_s;
        acc[a] = ax[a].max_accel_um_s2;
        spm[a] = ax[a].steps_per_mm_milli;
    }
    struct mc_axis line[4];
    mc_line(line, HZ, dist, spm, v, acc);
    long double origin[3];
    for (unsigned a = 0; a < 3; a++) {
        struct mc_result r = mc_check(&d->hal, 0, d->hal.log_len, a, &line[a]);
        EXPECT_EQ(r.steps, dist[a]);
        EXPECT(r.worst <= 2.0L);
        origin[a] = (long double)r.first - mc_time(&line[a], HZ, dist[a], 1);
    }
    EXPECT(fabsl(origin[1] - origin[0]) < 2.0L);
    EXPECT(fabsl(origin[2] - origin[0]) < 2.0L);
    EXPECT(mc_line_deviation(&d->hal, 0, d->hal.log_len, dist) <= 1.5L);
    tdev_free(d);
}

/* Three axes each allowed 48 kHz: together they are held at FW_MAX_AGGREGATE_RATE (measured over the cruise). */
static void test_aggregate_cap(void)
{
    struct tdev *d = tdev_new(3, HZ, 200000);
    for (uint8_t a = 0; a < 3; a++) {
        fcp_configure_axis_msg_t m;
        tdev_axis_defaults(&m, a);
        m.max_velocity_um_s = 600000; /* 48000 steps/s at 80 steps/mm */
        m.max_accel_um_s2 = 10000000;
        EXPECT_EQ(tdev_configure(d, a, &m), FCP_MSG_ACK);
    }
    EXPECT_EQ(tdev_home(d, 7), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 1000000));
    int32_t tgt[4] = {200000, 200000, 200000, 0};
    EXPECT_EQ(tdev_move(d, 1, 7, tgt), FCP_MSG_MOVE_QUEUED);
    EXPECT(tdev_run_idle(d, 30000000));
    size_t n = d->hal.log_len;
    EXPECT_EQ(n, 3u * 16000u);
    uint64_t t0 = d->hal.log[n / 4].tick, t1 = d->hal.log[3 * n / 4].tick;
    long double rate = (long double)(3 * n / 4 - n / 4) * HZ / (long double)(t1 - t0);
    EXPECT(rate <= FW_MAX_AGGREGATE_RATE * 1.001L && rate >= FW_MAX_AGGREGATE_RATE * 0.99L);
    tdev_free(d);
}

/* Backlash: the final approach is always in the configured direction; overshoot clamped to travel. */
static void test_backlash(void)
{
    for (int from_max = 0; from_max < 2; from_max++) {
        fcp_configure_axis_msg_t ax[3];
        struct tdev *d = setup(HZ, ax);
        ax[0].backlash_um = 1000;
        ax[0].flags = from_max ? FCP_AXIS_FLAG_APPROACH_FROM_MAX : 0;
        EXPECT_EQ(tdev_configure(d, 0, &ax[0]), FCP_MSG_ACK);
        EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
        EXPECT(tdev_run_idle(d, 1000000));
        const int32_t targets[] = {100000, 50000, 50000, 120000, 500, 299700, 0, 300000, 150000};
        int8_t want_dir = from_max ? -1 : 1;
        for (size_t i = 0; i < sizeof targets / sizeof targets[0]; i++) {
            int32_t tgt[4] = {targets[i], 0, 0, 0};
            int64_t start = d->hal.pos[0], goal = steps_of(&ax[0], targets[i]);
            size_t from = d->hal.log_len;
            EXPECT_EQ(tdev_move(d, (uint16_t)i, 1, tgt), FCP_MSG_MOVE_QUEUED);
            EXPECT(tdev_run_idle(d, 30000000));
            EXPECT_EQ(d->hal.pos[0], goal);
            int64_t lo = start, hi = start, pos = start;
            for (size_t k = from; k < d->hal.log_len; k++) {
                pos += d->hal.log[k].dir;
                lo = pos < lo ? pos : lo;
                hi = pos > hi ? pos : hi;
            }
            EXPECT(lo >= 0 && hi <= steps_of(&ax[0], 300000)); /* overshoot stays inside travel */
            bool reversing = (goal > start) != (want_dir > 0);
            bool clampable = from_max ? goal < steps_of(&ax[0], 300000) : goal > 0;
            if (goal != start && (!reversing || clampable)) {
                EXPECT_EQ(d->hal.log[d->hal.log_len - 1].dir, want_dir); /* last step in approach direction */
            }
            if (goal != start && reversing && clampable) {
                int64_t over = from_max ? hi : lo;
                int64_t expect = from_max ? goal + 80 : goal - 80; /* 1 mm at 80 steps/mm, clamped */
                if (expect < 0) {
                    expect = 0;
                }
                if (expect > steps_of(&ax[0], 300000)) {
                    expect = steps_of(&ax[0], 300000);
                }
                EXPECT_EQ(over, expect);
            }
            tdev_clear_events(d);
        }
        tdev_free(d);
    }
}

static void test_soft_limits(void)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(HZ, ax);
    fcp_move_msg_t m;
    memset(&m, 0, sizeof m);
    m.axis_mask = 2;
    m.target_um[1] = 300001;
    fcp_msg_t rsp;
    EXPECT_EQ(move_req(d, &m, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_OUT_OF_TRAVEL);
    EXPECT_EQ(rsp.u.error.field, MV_TARGET);
    EXPECT_EQ(rsp.u.error.detail, 300000);
    m.target_um[1] = -1;
    EXPECT_EQ(move_req(d, &m, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_OUT_OF_TRAVEL);
    EXPECT_EQ(rsp.u.error.detail, 0);
    m.axis_mask = 8; /* axis 3 does not exist on this 3-axis board */
    EXPECT_EQ(move_req(d, &m, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_AXIS_UNCONFIGURED);
    tdev_run(d, 100000);
    EXPECT_EQ(d->hal.steps_total, 0);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    tdev_free(d);
}

static void test_queue(void)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(HZ, ax);
    fcp_move_msg_t m;
    memset(&m, 0, sizeof m);
    m.axis_mask = 1;
    fcp_msg_t rsp;
    /* 1 running + MOTION_QUEUE waiting; one more is refused. */
    for (unsigned i = 0; i <= MOTION_QUEUE + 1; i++) {
        m.move_id = (uint16_t)i;
        m.target_um[0] = (int32_t)(i % 2 ? 10000 : 20000);
        uint8_t id = move_req(d, &m, &rsp);
        if (i <= MOTION_QUEUE) {
            EXPECT_EQ(id, FCP_MSG_MOVE_QUEUED);
            EXPECT_EQ(rsp.u.move_queued.queue_depth, i);
            EXPECT_EQ(rsp.u.move_queued.queue_free, MOTION_QUEUE - i);
        } else {
            EXPECT_EQ(id, FCP_MSG_ERROR);
            EXPECT_EQ(rsp.u.error.error, FCP_ERR_QUEUE_FULL);
        }
    }
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_MOVING);
    EXPECT(tdev_run_idle(d, 60000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_MOVE_DONE), MOTION_QUEUE + 1);
    for (unsigned i = 0; i <= MOTION_QUEUE; i++) {
        const fcp_msg_t *e = tdev_event(d, FCP_MSG_MOVE_DONE, i);
        EXPECT(e && e->u.move_done.move_id == i && e->u.move_done.result == FCP_MOVE_REACHED);
        EXPECT(e && e->u.move_done.queue_depth == MOTION_QUEUE - i);
    }
    /* QUEUE_LOW exactly once, when the depth fell to the default mark (2). */
    EXPECT_EQ(tdev_count(d, FCP_MSG_QUEUE_LOW), 1);
    const fcp_msg_t *low = tdev_event(d, FCP_MSG_QUEUE_LOW, 0);
    EXPECT(low && low->u.queue_low.queue_depth == 2 && low->u.queue_low.queue_free == MOTION_QUEUE - 2);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    EXPECT_EQ(d->hal.pos[0], steps_of(&ax[0], 20000));
    tdev_free(d);
}

/* STOP: deceleration (never a faster step than before), MOVE_DONE STOPPED for the running move only (the queued
 * one is dropped without MOVE_DONE, PROTOCOL.md 4.4), still homed. */
static void test_stop(void)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(HZ, ax);
    int32_t far[4] = {300000, 300000, 300000, 0}, back[4] = {0, 0, 0, 0};
    EXPECT_EQ(tdev_move(d, 1, 7, far), FCP_MSG_MOVE_QUEUED);
    EXPECT_EQ(tdev_move(d, 2, 7, back), FCP_MSG_MOVE_QUEUED);
    tdev_run(d, 1500000); /* cruising */
    size_t at = d->hal.log_len;
    EXPECT_EQ(tdev_simple(d, FCP_MSG_STOP), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 10000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_MOVE_DONE), 1);
    const fcp_msg_t *e0 = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(e0 && e0->u.move_done.move_id == 1 && e0->u.move_done.result == FCP_MOVE_STOPPED);
    EXPECT(e0 && e0->u.move_done.queue_depth == 0);
    for (unsigned a = 0; a < 3; a++) {
        EXPECT(d->hal.pos[a] > 0 && d->hal.pos[a] < steps_of(&ax[a], 300000));
        EXPECT_EQ(e0 ? e0->u.move_done.position_um[a] : -1,
                  (int32_t)((d->hal.pos[a] * 1000000 + ax[a].steps_per_mm_milli / 2) / ax[a].steps_per_mm_milli));
        /* after the STOP, intervals only grow (within a tick) */
        uint64_t prev = 0, last_iv = 0;
        for (size_t k = at; k < d->hal.log_len; k++) {
            if (d->hal.log[k].axis != a) {
                continue;
            }
            if (prev != 0) {
                uint64_t iv = d->hal.log[k].tick - prev;
                EXPECT(last_iv == 0 || iv + 1 >= last_iv);
                last_iv = iv;
            }
            prev = d->hal.log[k].tick;
        }
    }
    fcp_status_rsp_msg_t st;
    tdev_status(d, &st);
    EXPECT_EQ(st.state, FCP_STATE_IDLE);
    EXPECT_EQ(st.homed_mask, 7);
    EXPECT_EQ(st.queue_depth, 0);
    tdev_free(d);
}

/* Settle, then the trigger pulses: widths, intervals, TRIGGER_FIRED with the rising-edge device times. */
static void test_settle_trigger(void)
{
    fcp_configure_axis_msg_t ax[3];
    struct tdev *d = setup(HZ, ax);
    ax[1].settle_us = 7000;
    ax[0].settle_us = 3000;
    EXPECT_EQ(tdev_configure(d, 0, &ax[0]), FCP_MSG_ACK);
    EXPECT_EQ(tdev_configure(d, 1, &ax[1]), FCP_MSG_ACK);
    EXPECT_EQ(tdev_home(d, 3), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 1000000));
    tdev_clear_events(d);
    fcp_move_msg_t m;
    memset(&m, 0, sizeof m);
    m.move_id = 42;
    m.axis_mask = 3;
    m.flags = FCP_MOVE_FLAG_TRIGGER;
    m.target_um[0] = 20000;
    m.target_um[1] = 5000;
    m.trigger_width_us = 1500;
    m.trigger_count = 3;
    m.trigger_interval_us = 20000;
    size_t edges0 = d->hal.edges_len;
    EXPECT_EQ(move_req(d, &m, NULL), FCP_MSG_MOVE_QUEUED);
    EXPECT(tdev_run_idle(d, 10000000));
    uint64_t last_step = d->hal.log[d->hal.log_len - 1].tick;
    uint64_t rise[3] = {0}, fall[3] = {0};
    unsigned nr = 0, nf = 0;
    for (size_t i = edges0; i < d->hal.edges_len; i++) {
        const struct thal_edge *e = &d->hal.edges[i];
        if (e->out != HAL_OUT_TRIGGER) {
            continue;
        }
        if (e->level && nr < 3) {
            rise[nr++] = e->tick;
        }
        if (!e->level && nf < 3) {
            fall[nf++] = e->tick;
        }
    }
    EXPECT_EQ(nr, 3);
    EXPECT_EQ(nf, 3);
    EXPECT_EQ(rise[0] - last_step, thal_us(&d->hal, 7000)); /* the longest settle of the move's axes */
    for (unsigned i = 0; i < 3; i++) {
        EXPECT_EQ(fall[i] - rise[i], thal_us(&d->hal, 1500));
        if (i) {
            EXPECT_EQ(rise[i] - rise[i - 1], thal_us(&d->hal, 20000));
        }
        const fcp_msg_t *tf = tdev_event(d, FCP_MSG_TRIGGER_FIRED, i);
        EXPECT(tf && tf->u.trigger_fired.move_id == 42 && tf->u.trigger_fired.index == i &&
               tf->u.trigger_fired.count == 3);
        EXPECT(tf && tf->u.trigger_fired.time_us == rise[i] * 1000000u / HZ);
    }
    const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(done && done->u.move_done.result == FCP_MOVE_REACHED);
    EXPECT(done && done->u.move_done.time_us >= fall[2] * 1000000u / HZ);
    /* TRIGGER request without motion: pulses at once, move id NONE. */
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_TRIGGER, 0);
    req.u.trigger.width_us = 100;
    req.u.trigger.count = 2;
    req.u.trigger.interval_us = 1000;
    tdev_clear_events(d);
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ACK);
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ERROR); /* BUSY while the burst runs */
    EXPECT(tdev_run_idle(d, 1000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_TRIGGER_FIRED), 2);
    const fcp_msg_t *tf = tdev_event(d, FCP_MSG_TRIGGER_FIRED, 1);
    EXPECT(tf && tf->u.trigger_fired.move_id == FCP_MOVE_ID_NONE && tf->u.trigger_fired.index == 1);
    EXPECT(!d->hal.out[HAL_OUT_TRIGGER]);
    tdev_free(d);
}

int main(void)
{
    test_soft_limits();
    test_common_start();
    test_random_moves(HZ, 60);
    test_random_moves(1000000u, 20);
    test_aggregate_cap();
    test_backlash();
    test_queue();
    test_stop();
    test_settle_trigger();
    TEST_DONE();
}
