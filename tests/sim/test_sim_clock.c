/* The two clock modes: fast (time passes only while the board is busy, or when advanced) and real time (virtual
 * time follows CLOCK_MONOTONIC, a move takes its real duration).
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <time.h>

#include "simtest.h"

/* The boot delay the board adds at creation (BOARD_BOOT_NS) is the only time virtual may lead the wall. */
#define BOARD_BOOT_SLACK_US 3000u

static uint64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Configure axis 0 without limit switches, so HOME just declares the current position (no mechanics needed). */
static bool quick_home(struct simhost *h)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_CONFIGURE_AXIS, 0);
    fcp_configure_axis_msg_t *c = &m.u.configure_axis;
    *c = (fcp_configure_axis_msg_t){.axis = 0,
                                    .flags = 0,
                                    .steps_per_mm_milli = 80000,
                                    .travel_min_um = 0,
                                    .travel_max_um = 290000,
                                    .max_velocity_um_s = 100000,
                                    .max_accel_um_s2 = 1000000,
                                    .home_fast_um_s = 20000,
                                    .home_slow_um_s = 2000,
                                    .home_backoff_um = 2000,
                                    .home_position_um = 100000,
                                    .backlash_um = 0,
                                    .settle_us = 0};
    if (sh_call(h, &m, NULL) != FCP_MSG_ACK) {
        return false;
    }
    return sh_home(h, 0x1);
}

static void test_fast(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK && sh_identify(&h, NULL) && quick_home(&h), "setup");
    CHECK(fcsim_run_until_idle(h.sim, 1000000, NULL) == FC_OK, "settles");
    uint64_t t = fcsim_now_us(h.sim);
    CHECK(fcsim_run(h.sim, 1000000) == FC_OK && fcsim_now_us(h.sim) == t, "idle: time stands still");
    CHECK(fcsim_advance(h.sim, 1234) == FC_OK && fcsim_now_us(h.sim) == t + 1234, "advance is exact");
    uint64_t dl;
    CHECK(fcsim_next_deadline(h.sim, &dl) == FC_ERR_STATE, "no wall deadline in fast mode");

    /* A 20 mm move at 100 mm/s with 1000 mm/s^2 lasts d/v + v/a = 0.3 s of virtual time. */
    int32_t target[4] = {120000, 0, 0, 0};
    CHECK(sh_move(&h, 1, 0x1, target, 0, 0, 0), "move");
    uint64_t ran = 0;
    CHECK(fcsim_run_until_idle(h.sim, 10000000, &ran) == FC_OK, "runs to idle");
    CHECK(ran >= 300000 && ran < 320000, "busy for the move: %llu us", (unsigned long long)ran);
    fcp_msg_t ev;
    uint64_t t1 = fcsim_now_us(h.sim);
    CHECK(sh_wait_event(&h, FCP_MSG_MOVE_DONE, 1000, &ev, NULL) && fcsim_now_us(h.sim) == t1, "done already queued");

    CHECK(sh_move(&h, 2, 0x1, (int32_t[4]){100000, 0, 0, 0}, 0, 0, 0), "move back");
    t1 = fcsim_now_us(h.sim);
    CHECK(fcsim_run_until_idle(h.sim, 50000, &ran) == FC_ERR_AGAIN && ran == 50000 && fcsim_now_us(h.sim) == t1 + 50000,
          "bounded by max_us: %llu", (unsigned long long)ran);
    CHECK(fcsim_run_until_idle(h.sim, 10000000, NULL) == FC_OK, "finish");

    /* The host watchdog does not expire while an idle board waits for a slow host… */
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HEARTBEAT, 0);
    m.u.heartbeat.timeout_ms = 100;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_ACK, "heartbeat");
    sh_clear_events(&h);
    CHECK(fcsim_run_until_idle(h.sim, 1000, NULL) == FC_OK, "settles");
    uint64_t quiet = fcsim_now_us(h.sim);
    for (int i = 0; i < 10; i++) {
        CHECK(fcsim_run(h.sim, 0) == FC_OK, "run");
    }
    CHECK(fcsim_now_us(h.sim) == quiet, "an idle board's time stands still");
    sh_pump(&h, 0);
    CHECK(!sh_wait_event(&h, FCP_MSG_WATCHDOG_EXPIRED, 0, NULL, NULL), "no expiry without virtual time");
    /* …but does once virtual time passes. */
    CHECK(fcsim_advance(h.sim, 150000) == FC_OK, "advance past the timeout");
    CHECK(sh_wait_event(&h, FCP_MSG_WATCHDOG_EXPIRED, 1000, &ev, NULL) && ev.u.watchdog_expired.timeout_ms == 100,
          "watchdog expired");
    sh_close(&h);
}

static void test_realtime(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    cfg.clock = FCSIM_CLOCK_REALTIME;
    struct fcsim *s;
    uint64_t w0 = mono_us();
    CHECK(fcsim_create(&cfg, &s) == FC_OK, "create real-time");
    CHECK(fcsim_advance(s, 10) == FC_ERR_STATE && fcsim_run_until_idle(s, 10, NULL) == FC_ERR_STATE,
          "time is the wall clock's");
    uint64_t dl;
    CHECK(fcsim_next_deadline(s, &dl) == FC_OK, "a wall deadline");
    fcsim_destroy(s);

    /* The same 20 mm move takes at least its real duration. */
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create");
    uint64_t v0 = fcsim_now_us(h.sim);
    CHECK(v0 <= mono_us() - w0 + BOARD_BOOT_SLACK_US, "virtual time not ahead of the wall: %llu",
          (unsigned long long)v0);
    CHECK(sh_identify(&h, NULL) && quick_home(&h), "setup");
    int32_t target[4] = {120000, 0, 0, 0};
    uint64_t start = mono_us();
    CHECK(sh_move(&h, 1, 0x1, target, 0, 0, 0), "move");
    bool done = false;
    for (int i = 0; i < 4000 && !done; i++) {
        uint64_t ns;
        if (fcsim_next_deadline(h.sim, &ns) == FC_OK) {
            struct timespec ts = {(time_t)(ns / 1000000000u), (long)(ns % 1000000000u)};
            clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        }
        sh_pump(&h, 0);
        done = sh_wait_event(&h, FCP_MSG_MOVE_DONE, 0, NULL, NULL);
    }
    uint64_t took = mono_us() - start;
    CHECK(done && took >= 300000, "move done after %llu us of wall time (>= 300000)", (unsigned long long)took);
    CHECK(fcsim_now_us(h.sim) <= mono_us() - w0 + BOARD_BOOT_SLACK_US, "never ahead of the wall clock");
    sh_close(&h);
}

int main(void)
{
    test_fast();
    test_realtime();
    return simtest_result("test_sim_clock");
}
