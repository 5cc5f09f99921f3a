/* board_run: the virtual-time event loop — step interrupts, main-loop passes, CPU events and scheduled faults.
 * SPDX-License-Identifier: MIT */
#include "board.h"

/** Interrupts taken at one instant before the simulated CPU is charged one nanosecond (runaway guard). */
#define SAME_INSTANT_LIMIT 100000u

static void isr_fn(struct board *b)
{
    fw_core_step_isr(&b->core);
}

static void poll_fn(struct board *b)
{
    if (b->input_isr) {
        b->input_isr = false;
        fw_core_input_isr(&b->core);
    }
    fw_core_poll(&b->core);
}

void board_deliver_out(struct board *b)
{
    if (b->halt != HALT_NONE) {
        return;
    }
    if (board_inproc_usb(b)) {
        sim_dcd_pump_out(&b->host);
    }
}

/* Device microseconds `us` (since boot) as virtual ns. */
static uint64_t device_to_ns(const struct board *b, uint64_t us)
{
    if (us > (UINT64_MAX - b->boot_ns) / 1000u) {
        return UINT64_MAX;
    }
    return b->boot_ns + us * 1000u;
}

static void on_loop(struct board *b)
{
    b->loop_pending = false;
    if (b->idle_passes >= 2) {
        b->idle_passes = 0; /* woken at a deadline: watch the passes again */
    }
    board_deliver_out(b);
    board_call(b, poll_fn);
    if (b->halt != HALT_NONE) {
        return;
    }
    board_deliver_out(b);
    uint64_t next_us = UINT64_MAX;
    bool idle = fw_core_idle(&b->core, &next_us);
    /* A real main loop never stops polling; the board only believes "idle" after two passes in a row said so,
   * because work queued by the end of one pass (events raised after the link was served) goes out in the next. */
    b->idle_passes = idle ? b->idle_passes + 1 : 0;
    if (b->idle_passes < 2) {
        vclock_arm(&b->clock, VCLOCK_LOOP, b->clock.now_ns + (uint64_t)b->cfg.loop_period_us * 1000u);
    } else if (next_us == UINT64_MAX) {
        vclock_disarm(&b->clock, VCLOCK_LOOP);
    } else {
        uint64_t at = device_to_ns(b, next_us);
        vclock_arm(&b->clock, VCLOCK_LOOP, at > b->clock.now_ns ? at : b->clock.now_ns + 1000u);
    }
}

static void on_step(struct board *b)
{
    b->timer_armed = false;
    vclock_disarm(&b->clock, VCLOCK_STEP);
    board_call(b, isr_fn);
    b->idle_passes = 0;
    /* The main loop sees what the interrupt did within one loop period, as a busy-looping MCU would. */
    uint64_t soon = b->clock.now_ns + (uint64_t)b->cfg.loop_period_us * 1000u;
    if (b->halt == HALT_NONE && (!b->clock.armed[VCLOCK_LOOP] || b->clock.at_ns[VCLOCK_LOOP] > soon)) {
        vclock_arm(&b->clock, VCLOCK_LOOP, soon);
    }
}

/* Run the event of slot t due at at_ns. */
static void dispatch(struct board *b, enum vclock_timer t, uint64_t at_ns)
{
    if (at_ns > b->clock.now_ns) {
        b->same_instant = 0;
        vclock_set(&b->clock, at_ns);
    } else if (++b->same_instant > SAME_INSTANT_LIMIT) {
        b->same_instant = 0;
        vclock_set(&b->clock, b->clock.now_ns + 1u);
    }
    switch (t) {
    case VCLOCK_STEP:
        if (b->primask) { /* masked: the interrupt stays pending until the main loop unmasks */
            vclock_arm(&b->clock, VCLOCK_STEP, b->clock.now_ns + 1000u);
            b->masked_isr++;
            return;
        }
        on_step(b);
        return;
    case VCLOCK_LOOP:
        on_loop(b);
        return;
    case VCLOCK_FAULT:
        board_apply_due(b);
        return;
    case VCLOCK_CPU:
        board_cpu_event(b);
        return;
    case VCLOCK_COUNT:
        return;
    }
}

void board_run_to(struct board *b, uint64_t until_ns)
{
    enum vclock_timer t;
    uint64_t at;
    while (vclock_next(&b->clock, &t, &at) && at <= until_ns) {
        dispatch(b, t, at);
    }
    vclock_set(&b->clock, until_ns);
}

bool board_busy(struct board *b)
{
    if (b->halt == HALT_BOOTING || b->halt_action) {
        return true;
    }
    if (b->halt != HALT_NONE) {
        return false;
    }
    if (b->timer_armed || b->loop_pending || b->idle_passes < 2) {
        return true;
    }
    uint64_t next_us = UINT64_MAX;
    if (!fw_core_idle(&b->core, &next_us)) {
        return true;
    }
    /* Idle but with a deadline soon after an external input change: the firmware is debouncing it. */
    return next_us != UINT64_MAX && b->clock.now_ns < b->settle_until_ns &&
           device_to_ns(b, next_us) <= b->settle_until_ns;
}

bool board_run_busy(struct board *b, uint64_t limit_ns, bool stop_on_output)
{
    uint64_t produced = b->in_produced;
    board_apply_due(b);
    while (board_busy(b)) {
        if (stop_on_output && b->in_produced != produced && sim_dcd_in_pending(&b->host)) {
            return false;
        }
        enum vclock_timer t;
        uint64_t at;
        if (!vclock_next(&b->clock, &t, &at) || at > limit_ns) {
            vclock_set(&b->clock, limit_ns);
            return false;
        }
        dispatch(b, t, at);
    }
    return true;
}
