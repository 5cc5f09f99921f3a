/* Safety: hard limits during moves and at rest, e-stop latency in step periods (command, input sampled by the
 * step interrupt, EXTI hook), outputs' safe state, the host watchdog, interlock, driver fault, power loss, step
 * overrun, and what CLEAR_FAULT accepts.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "tdev.h"

#define HZ     96000000u
#define SW_MIN (-8000) /* physical min switch (home) */
#define SW_MAX 20000   /* physical max switch: 350 mm above the min switch */

/* Axis 0 with min and max switches (NO, active low), homed so that the min switch is 0 mm; axis 1 plain. */
static struct tdev *setup(void)
{
    struct tdev *d = tdev_new(2, HZ, 3000000);
    thal_switch(&d->hal, 0, 0, SW_MIN, true, 0);
    thal_switch(&d->hal, 0, 1, SW_MAX, true, 0);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CONFIG_WRITE, 0);
    req.u.config_write.key = FCP_CFG_LIMIT_ACTIVE_LOW;
    req.u.config_write.value = 0x3;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_CONFIG_VALUE);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 0);
    m.flags = FCP_AXIS_FLAG_LIMITS_FITTED;
    m.travel_max_um = 400000; /* soft limit beyond the max switch, so that a move can reach it */
    EXPECT_EQ(tdev_configure(d, 0, &m), FCP_MSG_ACK);
    EXPECT_EQ(tdev_configure(d, 1, NULL), FCP_MSG_ACK);
    EXPECT_EQ(tdev_home(d, 3), FCP_MSG_ACK);
    EXPECT(tdev_run_idle(d, 60000000));
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE);
    tdev_clear_events(d);
    d->hal.log_len = 0;
    return d;
}

static void set_aux(struct tdev *d, uint8_t mask, uint8_t value)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_SET_AUX, 0);
    req.u.set_aux.mask = mask;
    req.u.set_aux.value = value;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_AUX_STATE);
}

static void expect_aux_off(const struct tdev *d)
{
    for (unsigned n = 0; n < HAL_MAX_AUX_OUT; n++) {
        EXPECT(!d->hal.out[HAL_OUT_AUX0 + n]);
    }
    EXPECT(!d->hal.out[HAL_OUT_TRIGGER]);
}

static uint8_t clear_fault(struct tdev *d, fcp_msg_t *rsp)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CLEAR_FAULT, 0);
    return tdev_request(d, &req, rsp);
}

/* Start a long move of axis 0 and run into its cruise phase. Returns the cruise period in ticks. */
static uint64_t start_cruise(struct tdev *d, int32_t target_um)
{
    int32_t tgt[4] = {target_um, 0, 0, 0};
    EXPECT_EQ(tdev_move(d, 7, 1, tgt), FCP_MSG_MOVE_QUEUED);
    tdev_run(d, 500000);
    size_t n = d->hal.log_len;
    EXPECT(n > 2);
    return n > 2 ? d->hal.log[n - 1].tick - d->hal.log[n - 2].tick : 0;
}

static size_t steps_after(const struct tdev *d, uint64_t tick)
{
    size_t n = 0;
    for (size_t k = 0; k < d->hal.log_len; k++) {
        n += d->hal.log[k].tick >= tick;
    }
    return n;
}

static void test_hard_limit(void)
{
    struct tdev *d = setup();
    set_aux(d, 0x3, 0x3);
    int32_t tgt[4] = {380000, 0, 0, 0};
    EXPECT_EQ(tdev_move(d, 9, 1, tgt), FCP_MSG_MOVE_QUEUED);
    EXPECT(tdev_run_idle(d, 30000000));
    /* The step that closed the switch is the last one: the next interrupt sampled it and emitted nothing. */
    EXPECT_EQ(d->hal.pos[0], SW_MAX);
    const fcp_msg_t *lh = tdev_event(d, FCP_MSG_LIMIT_HIT, 0), *f = tdev_event(d, FCP_MSG_FAULT, 0);
    const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(lh && lh->u.limit_hit.axis == 0 && lh->u.limit_hit.side == 1);
    EXPECT(lh && lh->u.limit_hit.position_um == 350000);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_LIMIT && f->u.fault.axis == 0);
    EXPECT(done && done->u.move_done.move_id == 9 && done->u.move_done.result == FCP_MOVE_ABORTED);
    /* event order: LIMIT_HIT, FAULT, STATE_CHANGED(MOVING->FAULT), MOVE_DONE */
    EXPECT(d->n_ev >= 4 && d->ev[d->n_ev - 4].id == FCP_MSG_LIMIT_HIT && d->ev[d->n_ev - 3].id == FCP_MSG_FAULT &&
           d->ev[d->n_ev - 2].id == FCP_MSG_STATE_CHANGED && d->ev[d->n_ev - 1].id == FCP_MSG_MOVE_DONE);
    fcp_status_rsp_msg_t st;
    tdev_status(d, &st);
    EXPECT_EQ(st.state, FCP_STATE_FAULT);
    EXPECT_EQ(st.fault, FCP_FAULT_LIMIT);
    EXPECT_EQ(st.homed_mask, 0); /* position lost */
    EXPECT_EQ(st.limit_mask, HAL_IN_LIMIT_MAX(0));
    expect_aux_off(d);
    /* Still on the switch: CLEAR_FAULT refused; moved off by hand: accepted, UNHOMED, MOVE refused. */
    fcp_msg_t rsp;
    EXPECT_EQ(clear_fault(d, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_CAUSE_PERSISTS);
    EXPECT_EQ(rsp.u.error.detail, (int32_t)HAL_IN_LIMIT_MAX(0));
    thal_set_pos(&d->hal, 0, SW_MAX - 500);
    tdev_run(d, 10000);
    EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    EXPECT_EQ(tdev_move(d, 10, 1, tgt), FCP_MSG_ERROR);
    tdev_free(d);
    /* Pushed into a switch by hand while idle: debounced, then LIMIT_HIT + FAULT. */
    d = setup();
    thal_set_pos(&d->hal, 0, SW_MAX + 10);
    tdev_run(d, 1000);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_IDLE); /* not yet: debounce */
    tdev_run(d, 5000);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    EXPECT_EQ(tdev_count(d, FCP_MSG_LIMIT_HIT), 1);
    tdev_free(d);
}

/* ESTOP request processed at a known tick in mid-cruise: not a single step after it. */
static void test_estop_command(void)
{
    struct tdev *d = setup();
    set_aux(d, 0x1, 0x1);
    uint64_t period = start_cruise(d, 300000);
    uint64_t t_cmd = d->hal.now;
    d->hal.stops = 0;
    fcp_msg_t req;
    uint8_t frame[FCP_MAX_FRAME];
    size_t len;
    fcp_msg_init(&req, FCP_MSG_ESTOP, 999);
    EXPECT_ERR(fcp_msg_encode(&req, frame, sizeof frame, &len, NULL), FCP_ERR_OK);
    EXPECT_EQ(fw_core_link_rx(&d->core, frame, len), len);
    fw_core_poll(&d->core); /* processed now, at t_cmd */
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_ESTOP);
    tdev_run(d, 1000000);
    EXPECT_EQ(steps_after(d, t_cmd), 0);
    EXPECT(d->hal.stop_tick - t_cmd <= period); /* stepping ceased within one step period (here: at once) */
    EXPECT(d->hal.log[d->hal.log_len - 1].tick + period >= t_cmd);
    expect_aux_off(d);
    for (unsigned a = 0; a < 2; a++) {
        EXPECT(!d->hal.out[HAL_OUT_ENABLE0 + a]); /* drivers off */
    }
    const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(done && done->u.move_done.result == FCP_MOVE_ABORTED);
    EXPECT_EQ(tdev_count(d, FCP_MSG_FAULT), 0); /* a commanded e-stop is not a fault */
    fcp_status_rsp_msg_t st;
    tdev_status(d, &st);
    EXPECT_EQ(st.homed_mask, 0);
    /* recovery: CLEAR_FAULT (no cause) -> UNHOMED, drivers on; HOME again before moving */
    EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    EXPECT(d->hal.out[HAL_OUT_ENABLE0]);
    tdev_free(d);
}

/* E-stop button: sampled by the step interrupt (main loop slowed down so that only the interrupt can see it). */
static void test_estop_input(bool exti)
{
    struct tdev *d = setup();
    d->hal.poll_ticks = thal_us(&d->hal, 20000);
    uint64_t period = start_cruise(d, 300000);
    uint64_t t_press = d->hal.now + period / 3; /* between two steps */
    thal_run(&d->hal, t_press - d->hal.now);
    d->hal.stops = 0;
    thal_pins(&d->hal, 0, HAL_IN_ESTOP); /* pressed = LOW */
    if (exti) {
        fw_core_input_isr(&d->core);
    }
    tdev_run(d, 100000);
    EXPECT_EQ(steps_after(d, t_press), 0);
    EXPECT(d->hal.stops >= 1);
    uint64_t latency = d->hal.stop_tick - t_press;
    EXPECT(latency <= period); /* within one step period */
    if (exti) {
        EXPECT_EQ(latency, 0); /* the EXTI hook halts immediately */
    }
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_ESTOP);
    const fcp_msg_t *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_ESTOP_INPUT);
    d->hal.poll_ticks = thal_us(&d->hal, 20);
    fcp_msg_t rsp;
    EXPECT_EQ(clear_fault(d, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_CAUSE_PERSISTS);
    thal_pins(&d->hal, HAL_IN_ESTOP, 0);
    tdev_run(d, 5000);
    EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
    tdev_free(d);
}

static void test_watchdog(void)
{
    struct tdev *d = setup();
    set_aux(d, 0x1, 0x1);
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_HEARTBEAT, 0);
    req.u.heartbeat.timeout_ms = 100;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_ACK);
    int32_t tgt[4] = {300000, 0, 0, 0};
    EXPECT_EQ(tdev_move(d, 3, 1, tgt), FCP_MSG_MOVE_QUEUED);
    for (int i = 0; i < 10; i++) { /* a live host: requests every 60 ms keep it fed */
        tdev_run(d, 60000);
        fcp_status_rsp_msg_t st;
        tdev_status(d, &st);
        EXPECT_EQ(st.state, FCP_STATE_MOVING);
    }
    EXPECT_EQ(tdev_count(d, FCP_MSG_WATCHDOG_EXPIRED), 0);
    uint64_t last = d->core.sm.last_request_us;
    size_t before = d->hal.log_len;
    tdev_run(d, 99000);
    EXPECT_EQ(tdev_count(d, FCP_MSG_WATCHDOG_EXPIRED), 0);
    tdev_run(d, 2000);
    const fcp_msg_t *w = tdev_event(d, FCP_MSG_WATCHDOG_EXPIRED, 0), *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(w && w->u.watchdog_expired.timeout_ms == 100);
    EXPECT(w && w->u.watchdog_expired.time_us >= last + 100000 && w->u.watchdog_expired.time_us <= last + 100100);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_WATCHDOG);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    expect_aux_off(d);
    /* It decelerates: steps continue for a while, intervals growing, then MOVE_DONE ABORTED at rest. */
    size_t at = d->hal.log_len;
    EXPECT(tdev_run_idle(d, 5000000));
    EXPECT(d->hal.log_len > at + 10);
    for (size_t k = at + 2; k < d->hal.log_len; k++) {
        EXPECT(d->hal.log[k].tick - d->hal.log[k - 1].tick + 1 >= d->hal.log[k - 1].tick - d->hal.log[k - 2].tick);
    }
    const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(done && done->u.move_done.result == FCP_MOVE_ABORTED);
    EXPECT(d->hal.log_len > before);
    /* fires once per silence; a watchdog fault clears at once */
    tdev_run(d, 500000);
    EXPECT_EQ(tdev_count(d, FCP_MSG_WATCHDOG_EXPIRED), 1);
    EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
    tdev_free(d);
}

static void test_interlock_driver_power(void)
{
    /* Interlock required: opening it during a move faults, decelerates, and switches the light off. */
    struct tdev *d = setup();
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_CONFIG_WRITE, 0);
    req.u.config_write.key = FCP_CFG_INTERLOCK_REQUIRED;
    req.u.config_write.value = 1;
    EXPECT_EQ(tdev_request(d, &req, NULL), FCP_MSG_CONFIG_VALUE);
    set_aux(d, 0x1, 0x1);
    start_cruise(d, 300000);
    thal_pins(&d->hal, HAL_IN_INTERLOCK, 0); /* open = HIGH */
    EXPECT(tdev_run_idle(d, 5000000));
    const fcp_msg_t *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_INTERLOCK);
    EXPECT(!d->hal.out[HAL_OUT_AUX0]);
    EXPECT_EQ(clear_fault(d, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_CAUSE_PERSISTS);
    thal_pins(&d->hal, 0, HAL_IN_INTERLOCK);
    tdev_run(d, 5000);
    EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
    tdev_free(d);
    /* Driver fault and power loss: stepping halts at the next interrupt. */
    const uint32_t pins[2] = {HAL_IN_DRIVER_FAULT, HAL_IN_POWER_GOOD};
    const uint8_t codes[2] = {FCP_FAULT_DRIVER, FCP_FAULT_POWER};
    for (int i = 0; i < 2; i++) {
        d = setup();
        uint64_t period = start_cruise(d, 300000);
        uint64_t t = d->hal.now;
        d->hal.stops = 0;
        thal_pins(&d->hal, 0, pins[i]); /* both active LOW */
        tdev_run(d, 100000);
        EXPECT_EQ(steps_after(d, t), 0);
        EXPECT(d->hal.stop_tick - t <= period);
        f = tdev_event(d, FCP_MSG_FAULT, 0);
        EXPECT(f && f->u.fault.fault == codes[i]);
        EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
        EXPECT_EQ(clear_fault(d, &rsp), FCP_MSG_ERROR);
        thal_pins(&d->hal, pins[i], 0);
        tdev_run(d, 5000);
        EXPECT_EQ(clear_fault(d, NULL), FCP_MSG_ACK);
        tdev_free(d);
    }
}

/* An interrupt that runs a whole step period late halts with fault OVERRUN. */
static void test_overrun(void)
{
    struct tdev *d = setup();
    uint64_t period = start_cruise(d, 300000);
    d->hal.isr_latency = period + 10;
    tdev_run(d, 100000);
    const fcp_msg_t *f = tdev_event(d, FCP_MSG_FAULT, 0);
    EXPECT(f && f->u.fault.fault == FCP_FAULT_OVERRUN);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    tdev_free(d);
    /* small latencies are tolerated (and do not accumulate: steps stay on their schedule) */
    d = setup();
    period = start_cruise(d, 300000);
    d->hal.isr_latency = period / 2;
    EXPECT(tdev_run_idle(d, 10000000));
    EXPECT_EQ(tdev_count(d, FCP_MSG_FAULT), 0);
    EXPECT_EQ(d->hal.pos[0], 300000 / 1000 * 80 + SW_MIN);
    tdev_free(d);
}

static fcp_status_rsp_msg_t snapshot(const struct tdev *d)
{
    fcp_msg_t m;
    EXPECT_ERR(fcp_msg_unpack(FCP_MSG_STATUS_RSP, fw_core_status_snapshot(&d->core), FW_STATUS_PAYLOAD, &m, NULL),
               FCP_ERR_OK);
    return m.u.status_rsp;
}

/* The second channel (USB vendor control requests): another program stops a move and reads the status without
 * the protocol link. STOP decelerates like the request (MOVE_DONE STOPPED, position valid), ESTOP stops at once. */
static void test_second_channel(void)
{
    struct tdev *d = setup();
    EXPECT(!fw_core_safety_request(&d->core, FCP_MSG_MOVE)); /* only STOP and ESTOP */
    start_cruise(d, 300000);
    fcp_status_rsp_msg_t st = snapshot(d);
    EXPECT_EQ(st.state, FCP_STATE_MOVING);
    EXPECT(st.position_um[0] > 0 && st.moving_mask == 1);
    EXPECT(fw_core_safety_request(&d->core, FCP_MSG_STOP));
    EXPECT(tdev_run_idle(d, 5000000));
    const fcp_msg_t *done = tdev_event(d, FCP_MSG_MOVE_DONE, 0);
    EXPECT(done && done->u.move_done.result == FCP_MOVE_STOPPED);
    st = snapshot(d);
    EXPECT_EQ(st.state, FCP_STATE_IDLE);
    EXPECT(done && st.position_um[0] == done->u.move_done.position_um[0] && st.position_um[0] < 300000);
    EXPECT_EQ(st.homed_mask, 3); /* a STOP keeps the positions */
    tdev_clear_events(d);
    uint64_t period = start_cruise(d, 300000);
    uint64_t t_req = d->hal.now;
    EXPECT(fw_core_safety_request(&d->core, FCP_MSG_ESTOP));
    fw_core_poll(&d->core);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_ESTOP);
    tdev_run(d, 100000);
    EXPECT(d->hal.stop_tick - t_req <= period);
    EXPECT_EQ(snapshot(d).state, FCP_STATE_ESTOP);
    EXPECT_EQ(snapshot(d).homed_mask, 0);
    tdev_free(d);
}

int main(void)
{
    test_hard_limit();
    test_estop_command();
    test_estop_input(false);
    test_estop_input(true);
    test_watchdog();
    test_interlock_driver_power();
    test_overrun();
    test_second_channel();
    TEST_DONE();
}
