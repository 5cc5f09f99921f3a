/* machine.c — device state, fault latch and recovery, e-stop, outputs, host watchdog, reboot (rules in machine.h).
 * SPDX-License-Identifier: MIT
 * The supervisor: the only writer of the state, it calls down into homing, motion and inputs and acts on what they
 * report (struct fw_report); none of them calls it. */
#include "fwcore/machine.h"

#include "fwcore/core.h"
#include "fwcore/events.h"

static uint64_t now_us(const struct fw_core *c)
{
    return c->hal->clock_us(c->hal->ctx);
}

/* Drive an output if the board has it. */
static void out(const struct fw_core *c, unsigned idx, bool on)
{
    if (c->hal->outputs_present & (1u << idx)) {
        c->hal->set_output(c->hal->ctx, (uint8_t)idx, on);
    }
}

static void drivers(struct fw_core *c, bool on)
{
    c->sm.drivers_on = on;
    for (unsigned a = 0; a < c->hal->axis_count; a++) {
        out(c, HAL_OUT_ENABLE0 + a, on);
    }
}

void machine_set_aux(struct fw_core *c, uint8_t mask, uint8_t value)
{
    struct machine *sm = &c->sm;
    sm->aux_out = (uint8_t)(((sm->aux_out & ~mask) | (value & mask)) & ((1u << HAL_MAX_AUX_OUT) - 1u));
    for (unsigned n = 0; n < HAL_MAX_AUX_OUT; n++) {
        out(c, HAL_OUT_AUX0 + n, (sm->aux_out >> n) & 1u);
    }
}

void machine_outputs_safe(struct fw_core *c, bool drivers_off)
{
    machine_set_aux(c, 0xFF, 0);
    if (!stepper_busy(&c->st)) {
        out(c, HAL_OUT_TRIGGER, c->cfg.dev[FW_DK_TRIGGER_ACTIVE_LOW] != 0); /* inactive level */
    }
    if (drivers_off) {
        drivers(c, false);
    }
}

void machine_init(struct fw_core *c)
{
    struct machine *sm = &c->sm;
    sm->state = FCP_STATE_BOOT;
    sm->fault = FCP_FAULT_NONE;
    sm->fault_axis = FCP_NONE_U8;
    sm->fault_detail = 0;
    sm->homed = 0;
    sm->aux_out = 0;
    sm->watchdog_ms = (uint16_t)c->cfg.dev[FW_DK_WATCHDOG_DEFAULT_MS];
    sm->watchdog_fired = false;
    sm->reboot = MACHINE_REBOOT_NONE;
    out(c, HAL_OUT_TRIGGER, c->cfg.dev[FW_DK_TRIGGER_ACTIVE_LOW] != 0);
    machine_set_aux(c, 0xFF, (uint8_t)c->cfg.dev[FW_DK_OUTPUTS_AT_BOOT]);
    drivers(c, true);
    machine_host_alive(c);
}

void machine_set_state(struct fw_core *c, uint8_t state)
{
    uint8_t old = c->sm.state;
    if (old != state) {
        c->sm.state = state;
        ev_state_changed(c, old, state);
    }
}

void machine_settle_state(struct fw_core *c)
{
    uint8_t s = c->sm.state;
    if (s != FCP_STATE_UNHOMED && s != FCP_STATE_IDLE && s != FCP_STATE_HOMING && s != FCP_STATE_MOVING) {
        return;
    }
    uint8_t cfgd = c->cfg.configured;
    machine_set_state(c, (cfgd != 0 && (c->sm.homed & cfgd) == cfgd) ? FCP_STATE_IDLE : FCP_STATE_UNHOMED);
}

void machine_fault(struct fw_core *c, uint8_t code, uint8_t axis, int32_t detail, bool halt)
{
    struct machine *sm = &c->sm;
    if (halt) {
        stepper_halt(c);
    }
    if (sm->state == FCP_STATE_ESTOP || sm->state == FCP_STATE_FAULT) {
        motion_abort(c); /* first fault wins; only make sure nothing keeps going */
        return;
    }
    sm->fault = code;
    sm->fault_axis = axis;
    sm->fault_detail = detail;
    sm->homed = 0;
    ev_fault(c, code, axis, detail);
    homing_abort(c);
    machine_set_state(c, FCP_STATE_FAULT);
    motion_abort(c);
    machine_outputs_safe(c, false);
}

void machine_report(struct fw_core *c, struct fw_report r)
{
    if (r.kind == FW_REPORT_SETTLE) {
        machine_settle_state(c);
    } else if (r.kind == FW_REPORT_FAULT) {
        machine_fault(c, r.fault, r.axis, r.detail, r.halt);
    }
}

fcp_err_t machine_home(struct fw_core *c, uint8_t mask, fcp_diag_t *diag)
{
    fcp_err_t e = homing_start(c, mask, diag);
    if (e == FCP_ERR_OK) {
        machine_set_state(c, FCP_STATE_HOMING);
        machine_report(c, homing_begin(c));
    }
    return e;
}

fcp_err_t machine_move(struct fw_core *c, const fcp_move_msg_t *m, fcp_move_queued_msg_t *rsp, fcp_diag_t *diag)
{
    bool start;
    fcp_err_t e = motion_submit(c, m, rsp, diag, &start);
    if (e == FCP_ERR_OK && start) {
        machine_set_state(c, FCP_STATE_MOVING);
        machine_report(c, motion_start(c, m));
    }
    return e;
}

void machine_stop(struct fw_core *c)
{
    if (homing_active(c)) {
        homing_abort(c);
        machine_set_state(c, FCP_STATE_UNHOMED);
    }
    motion_stop(c);
}

void machine_estop(struct fw_core *c, bool from_input)
{
    struct machine *sm = &c->sm;
    stepper_halt(c);
    if (sm->state == FCP_STATE_ESTOP) {
        return;
    }
    if (from_input) {
        sm->fault = FCP_FAULT_ESTOP_INPUT;
        sm->fault_axis = FCP_NONE_U8;
        sm->fault_detail = 0;
        ev_fault(c, FCP_FAULT_ESTOP_INPUT, FCP_NONE_U8, 0);
    }
    sm->homed = 0;
    homing_abort(c);
    machine_set_state(c, FCP_STATE_ESTOP);
    motion_abort(c);
    machine_outputs_safe(c, true);
}

uint32_t machine_fault_cause(const struct fw_core *c, uint8_t fault)
{
    /* Raw or debounced: a level that is still settling counts as present (the safe side). */
    uint32_t d = inputs_debounced(c) | inputs_asserted(c);
    uint32_t cause = d & HAL_IN_ESTOP;
    cause |= d & (HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD);
    if (c->cfg.dev[FW_DK_INTERLOCK_REQUIRED] != 0) {
        cause |= d & HAL_IN_INTERLOCK;
    }
    if (fault == FCP_FAULT_LIMIT) {
        cause |= d & inputs_limit_mask(c);
    }
    return cause;
}

fcp_err_t machine_clear_fault(struct fw_core *c, int32_t *detail)
{
    struct machine *sm = &c->sm;
    if (stepper_busy(&c->st)) {
        return FCP_ERR_BUSY;
    }
    uint32_t cause = machine_fault_cause(c, sm->fault);
    if (cause != 0) {
        *detail = (int32_t)cause;
        return FCP_ERR_CAUSE_PERSISTS;
    }
    sm->fault = FCP_FAULT_NONE;
    sm->fault_axis = FCP_NONE_U8;
    sm->fault_detail = 0;
    drivers(c, true);
    machine_set_state(c, FCP_STATE_UNHOMED);
    return FCP_ERR_OK;
}

void machine_host_alive(struct fw_core *c)
{
    c->sm.last_request_us = now_us(c);
    c->sm.watchdog_fired = false;
}

bool machine_poll(struct fw_core *c)
{
    struct machine *sm = &c->sm;
    uint64_t now = now_us(c);
    if (sm->watchdog_ms != 0 && !sm->watchdog_fired && now - sm->last_request_us >= 1000u * (uint64_t)sm->watchdog_ms) {
        sm->watchdog_fired = true;
        ev_watchdog_expired(c, sm->watchdog_ms);
        if (sm->state == FCP_STATE_FAULT || sm->state == FCP_STATE_ESTOP) {
            machine_outputs_safe(c, false);
        } else {
            machine_fault(c, FCP_FAULT_WATCHDOG, FCP_NONE_U8, sm->watchdog_ms, false);
        }
    }
    if (sm->reboot != MACHINE_REBOOT_NONE &&
        (link_tx_pending(&c->link) == 0 || now - sm->reboot_since_us >= MACHINE_REBOOT_WAIT_US)) {
        const struct hal_ops *h = c->hal;
        uint8_t kind = sm->reboot;
        sm->reboot = MACHINE_REBOOT_NONE;
        stepper_halt(c);
        machine_outputs_safe(c, true);
        if (kind == MACHINE_REBOOT_BOOTLOADER) {
            h->enter_bootloader(h->ctx);
        } else {
            h->reset(h->ctx);
        }
        return true; /* only a simulator's reset returns: the caller boots the core again */
    }
    return false;
}

/* LIMIT_HIT and FAULT LIMIT for the lowest pressed fitted switch in `bits`. */
static void limit_fault(struct fw_core *c, uint32_t bits, uint64_t time_us)
{
    unsigned b = 0;
    while (!(bits & (1u << b))) {
        b++;
    }
    uint8_t axis = (uint8_t)(b / 2u), side = (uint8_t)(b & 1u);
    ev_limit_hit(c, axis, side, c->st.pos[axis], time_us);
    machine_fault(c, FCP_FAULT_LIMIT, axis, side, true);
}

void machine_on_halt(struct fw_core *c, uint32_t bits, uint64_t time_us)
{
    if (bits & HAL_IN_ESTOP) {
        machine_estop(c, true);
    } else if (bits & HAL_IN_POWER_GOOD) {
        machine_fault(c, FCP_FAULT_POWER, FCP_NONE_U8, 0, true);
    } else if (bits & HAL_IN_DRIVER_FAULT) {
        machine_fault(c, FCP_FAULT_DRIVER, FCP_NONE_U8, 0, true);
    } else if (bits & HAL_IN_LIMITS_ALL) {
        limit_fault(c, bits & HAL_IN_LIMITS_ALL, time_us);
    }
}

void machine_poll_inputs(struct fw_core *c)
{
    uint64_t now = inputs_poll(c);
    uint32_t raw = inputs_asserted(c), d = inputs_debounced(c);
    uint8_t state = c->sm.state;
    if ((raw & HAL_IN_ESTOP) && state != FCP_STATE_ESTOP) {
        machine_estop(c, true);
        return;
    }
    if (d & (HAL_IN_POWER_GOOD | HAL_IN_DRIVER_FAULT)) {
        machine_on_halt(c, d & (HAL_IN_POWER_GOOD | HAL_IN_DRIVER_FAULT), now);
    }
    if ((d & HAL_IN_INTERLOCK) && c->cfg.dev[FW_DK_INTERLOCK_REQUIRED] != 0) {
        machine_fault(c, FCP_FAULT_INTERLOCK, FCP_NONE_U8, 0, false);
    }
    uint32_t limits = d & inputs_limit_mask(c);
    if (state == FCP_STATE_HOMING) {
        limits &= ~homing_switch(c);
    }
    bool watched = c->st.phase == STEPPER_MOTION; /* the interrupt checks limits itself while stepping */
    if (limits != 0 && !watched &&
        (state == FCP_STATE_IDLE || state == FCP_STATE_MOVING || state == FCP_STATE_HOMING)) {
        limit_fault(c, limits, now);
    }
}
