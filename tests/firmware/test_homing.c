/* Homing with simulated switches: NO and NC wiring, bouncing contacts, min and max ends, several axes in order,
 * every failure (not found, stuck before/after back-off, lost during the slow approach, bounce at confirm, stuck
 * at release), STOP and e-stop during homing, other limit switches during homing, axes without switches.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fwcore/homing.h"
#include "tdev.h"

#define HZ 96000000u
#define SW (-8000) /* physical switch position (steps): 100 mm below the start at 80 steps/mm */

/* Device with axis 0 (and 1) fitted with a min switch at SW, NO (active low) or NC (active high) wiring. */
static struct tdev *setup(bool nc, uint64_t bounce_us, bool to_max)
{
    struct tdev *d = tdev_new(2, HZ, 2000000);
    for (unsigned a = 0; a < 2; a++) {
        thal_switch(&d->hal, a, to_max ? 1 : 0, to_max ? -SW : SW, !nc, thal_us(&d->hal, bounce_us));
    }
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK); /* hal_ops.inputs_present is fixed while a core runs */
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CONFIG_WRITE, 0);
    req.u.config_write.key = FCP_CFG_LIMIT_ACTIVE_LOW;
    req.u.config_write.value = nc ? 0 : 0xFF;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_CONFIG_VALUE);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 0);
    m.flags = FCP_AXIS_FLAG_LIMITS_FITTED | (to_max ? FCP_AXIS_FLAG_HOME_TO_MAX : 0);
    m.home_position_um = to_max ? 300000 : 0;
    EXPECT_EQ(tdev_configure(d, 0, &m), FCP_MSG_ACK);
    return d;
}

/* Run until homing ends (or `phase` is reached, then return true). */
static bool run_to_phase(struct tdev *d, uint8_t phase, uint64_t max_us)
{
    for (uint64_t t = 0; t < max_us; t += 100) {
        if (d->core.ho.phase == phase) {
            return true;
        }
        tdev_run(d, 100);
    }
    return d->core.ho.phase == phase;
}

static void expect_success(struct tdev *d, unsigned axis, int64_t tol)
{
    const fcp_msg_t *h = tdev_event(d, FCP_MSG_HOMED, 0);
    EXPECT(h && h->u.homed.axis == axis && h->u.homed.result == 0);
    EXPECT_EQ(tdev_count(d, FCP_MSG_FAULT), 0);
    int32_t home_um = d->core.cfg.axis[axis].home_position_um;
    bool to_max = d->core.cfg.axis[axis].flags & FCP_AXIS_FLAG_HOME_TO_MAX;
    int32_t back = to_max ? -2000 : 2000;
    EXPECT_EQ(h ? h->u.homed.position_um : -1, home_um + back);
    /* the switch point is the home position: firmware position - physical position is exactly the offset */
    int64_t sw = to_max ? -SW : SW, home_steps = home_um / 1000 * 80;
    int64_t err = (d->core.st.pos[axis] - d->hal.pos[axis]) - (home_steps - sw);
    EXPECT(err >= -tol && err <= tol);
    EXPECT(!d->hal.sw[axis][to_max].pressed);
    EXPECT_EQ(d->core.sm.homed & (1u << axis), 1u << axis);
}

static void test_success(void)
{
    for (int nc = 0; nc < 2; nc++) {
        for (int to_max = 0; to_max < 2; to_max++) {
            struct tdev *d = setup(nc, 0, to_max);
            tdev_clear_events(d);
            EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
            EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_HOMING);
            EXPECT(tdev_run_idle(d, 60000000));
            expect_success(d, 0, 0);
            EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
            const fcp_msg_t *sc = tdev_event(d, FCP_MSG_STATE_CHANGED, tdev_count(d, FCP_MSG_STATE_CHANGED) - 1);
            EXPECT(sc && sc->u.state_changed.old_state == FCP_STATE_HOMING &&
                   sc->u.state_changed.new_state == FCP_STATE_IDLE);
            /* the slow touch ran at home_slow: 2 mm/s = 160 steps/s; the last 2 mm back-off at home_fast */
            uint64_t min_iv = UINT64_MAX;
            for (size_t k = 1; k < d->hal.log_len; k++) {
                uint64_t iv = d->hal.log[k].tick - d->hal.log[k - 1].tick;
                min_iv = iv < min_iv ? iv : min_iv;
            }
            EXPECT(min_iv >= HZ / 1600u); /* never above home_fast = 20 mm/s = 1600 steps/s */
            tdev_free(d);
        }
    }
}

static void test_bounce(void)
{
    /* Bounce shorter than a slow-approach step: the switch point is exact. */
    struct tdev *d = setup(false, 500, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    expect_success(d, 0, 0);
    tdev_free(d);
    /* 20 ms of chatter at 6.25 ms per slow step: the touch is taken at the first pressed sample (a few steps
       early at most), the debounced checks still pass. */
    d = setup(true, 20000, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    expect_success(d, 0, 4);
    tdev_free(d);
}

static void test_start_on_switch(void)
{
    struct tdev *d = setup(false, 0, false);
    d->hal.pos[0] = SW - 40; /* resting on the switch (the head was pushed there by hand) */
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    expect_success(d, 0, 0);
    tdev_free(d);
}

static void expect_failure(struct tdev *d, int32_t detail)
{
    EXPECT(tdev_run_idle(d, 60000000));
    const fcp_msg_t *h = tdev_event(d, FCP_MSG_HOMED, 0), *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(h && h->u.homed.result == 1);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_HOMING_FAILED && f->u.fault.axis == 0 && f->u.fault.detail == detail);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    fcp_status_rsp_msg_t st;
    tdev_status(d, &st);
    EXPECT_EQ(st.fault, FCP_FAULT_HOMING_FAILED);
    EXPECT_EQ(st.homed_mask, 0);
    EXPECT_EQ(st.moving_mask, 0);
}

static void test_failures(void)
{
    /* Switch missing: the seek covers exactly travel + 10 % (330 mm = 26400 steps), then fails. */
    struct tdev *d = setup(false, 0, false);
    d->hal.sw[0][0].missing = true;
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    expect_failure(d, HOMING_NOT_FOUND);
    EXPECT_EQ(d->hal.pos[0], -26400);
    tdev_free(d);
    /* Stuck pressed from the start. */
    d = setup(false, 0, false);
    d->hal.sw[0][0].stuck = true;
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    expect_failure(d, HOMING_STUCK_AT_START);
    tdev_free(d);
    /* Sticks after the first touch (welded contact). */
    d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(run_to_phase(d, HOMING_BACKOFF, 30000000));
    d->hal.sw[0][0].stuck = true;
    expect_failure(d, HOMING_STUCK_BACKOFF);
    tdev_free(d);
    /* Lost during the slow approach (wire broke). */
    d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(run_to_phase(d, HOMING_APPROACH, 30000000));
    d->hal.sw[0][0].missing = true;
    expect_failure(d, HOMING_NOT_FOUND_SLOW);
    tdev_free(d);
    /* The touch was a spike: not pressed at rest. */
    d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(run_to_phase(d, HOMING_CONFIRM, 30000000));
    d->hal.sw[0][0].missing = true;
    expect_failure(d, HOMING_BOUNCE);
    tdev_free(d);
    /* Sticks during the final back-off. */
    d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(run_to_phase(d, HOMING_RELEASE, 30000000));
    d->hal.sw[0][0].stuck = true;
    expect_failure(d, HOMING_STUCK_RELEASE);
    tdev_free(d);
}

/* Two axes: ascending order, HOMED each, one STATE_CHANGED to IDLE at the end. */
static void test_two_axes(void)
{
    struct tdev *d = setup(false, 0, false);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 1);
    m.flags = FCP_AXIS_FLAG_LIMITS_FITTED;
    EXPECT_EQ(tdev_configure(d, 1, &m), FCP_MSG_ACK);
    tdev_clear_events(d);
    EXPECT_EQ(tdev_home(d, 3), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_HOMED), 2);
    const fcp_msg_t *h0 = tdev_event(d, FCP_MSG_HOMED, 0), *h1 = tdev_event(d, FCP_MSG_HOMED, 1);
    EXPECT(h0 && h0->u.homed.axis == 0 && h1 && h1->u.homed.axis == 1);
    EXPECT_EQ(tdev_count(d, FCP_MSG_STATE_CHANGED), 2); /* UNHOMED -> HOMING -> IDLE */
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    /* axis 1 started only after axis 0 had finished */
    size_t last0 = 0, first1 = SIZE_MAX;
    for (size_t k = 0; k < d->hal.log_len; k++) {
        if (d->hal.log[k].axis == 0) {
            last0 = k;
        }
        if (d->hal.log[k].axis == 1 && first1 == SIZE_MAX) {
            first1 = k;
        }
    }
    EXPECT(first1 > last0);
    /* homing one of two configured axes ends UNHOMED */
    EXPECT_EQ(tdev_configure(d, 1, &m), FCP_MSG_ACK);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    tdev_free(d);
}

static void test_interruptions(void)
{
    /* STOP: homing aborted, UNHOMED, the axis decelerates (never a shorter interval after the STOP). */
    struct tdev *d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    tdev_run(d, 500000);
    size_t at = d->hal.log_len;
    EXPECT_EQ(tdev_simple(d, FCP_MSG_STOP), FCP_MSG_ACK);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    EXPECT(tdev_run_idle(d, 5000000));
    EXPECT(d->hal.log_len > at);
    for (size_t k = at + 2; k < d->hal.log_len; k++) {
        EXPECT(d->hal.log[k].tick - d->hal.log[k - 1].tick + 1 >= d->hal.log[k - 1].tick - d->hal.log[k - 2].tick);
    }
    EXPECT_EQ(d->core.sm.homed, 0);
    EXPECT_EQ(tdev_count(d, FCP_MSG_HOMED), 0);
    tdev_free(d);
    /* E-stop during homing. */
    d = setup(false, 0, false);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    tdev_run(d, 500000);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_ESTOP), FCP_MSG_ACK);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_ESTOP);
    size_t n = d->hal.log_len;
    tdev_run(d, 1000000);
    EXPECT_EQ(d->hal.log_len, n);
    tdev_free(d);
    /* Another axis's fitted limit switch closes during homing: FAULT LIMIT at once. */
    d = setup(false, 0, false);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 1);
    m.flags = FCP_AXIS_FLAG_LIMITS_FITTED;
    EXPECT_EQ(tdev_configure(d, 1, &m), FCP_MSG_ACK);
    EXPECT_EQ(tdev_home(d, 1), FCP_MSG_ACK);
    tdev_run(d, 300000);
    d->hal.sw[1][0].stuck = true;
    EXPECT(tdev_run_idle(d, 5000000));
    const fcp_msg_t *lh = tdev_event(d, FCP_MSG_LIMIT_HIT, 0), *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(lh && lh->u.limit_hit.axis == 1 && lh->u.limit_hit.side == 0);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_LIMIT);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    tdev_free(d);
}

/* An axis without switches: HOME declares the current position to be home_position_um. */
static void test_no_switches(void)
{
    struct tdev *d = tdev_new(2, HZ, 0);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 1);
    m.home_position_um = 12345;
    EXPECT_EQ(tdev_configure(d, 1, &m), FCP_MSG_ACK);
    EXPECT_EQ(tdev_home(d, 2), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 100000));
    const fcp_msg_t *h = tdev_event(d, FCP_MSG_HOMED, 0);
    EXPECT(h && h->u.homed.axis == 1 && h->u.homed.result == 0);
    EXPECT_EQ(h ? h->u.homed.position_um : -1, 12350); /* 12345 um = 987.6 steps -> 988 steps = 12350 um */
    EXPECT_EQ(d->hal.steps_total, 0);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    /* HOME of an unconfigured axis */
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_HOME, 0);
    req.u.home.axis_mask = 1;
    EXPECT_EQ(tdev_request(d, &req, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_AXIS_UNCONFIGURED);
    EXPECT_EQ(rsp.u.error.detail, 0);
    tdev_free(d);
}

int main(void)
{
    test_success();
    test_bounce();
    test_start_on_switch();
    test_failures();
    test_two_axes();
    test_interruptions();
    test_no_switches();
    TEST_DONE();
}
