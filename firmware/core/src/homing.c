/* homing.c — the homing sequence of homing.h: seek fast, back off, approach slowly, confirm, set, release.
 * SPDX-License-Identifier: MIT
 * Calls down only (motion's planner, inputs, stepper, events): the end of the sequence and its failures are
 * returned to the machine as a struct fw_report. */
#include "fwcore/homing.h"

#include <string.h>

#include "fwcore/config_fields.h"
#include "fwcore/core.h"
#include "fwcore/events.h"

/** Longest extra wait for a chattering switch to settle before judging it (us). */
#define HOMING_SETTLE_TIMEOUT_US 100000u

void homing_init(struct fw_core *c)
{
    memset(&c->ho, 0, sizeof c->ho);
}

bool homing_active(const struct fw_core *c)
{
    return c->ho.phase != HOMING_IDLE;
}

static const fcp_configure_axis_msg_t *axis_cfg(const struct fw_core *c)
{
    return &c->cfg.axis[c->ho.axis];
}

/* The home switch input of the axis being homed. */
static uint32_t home_bit(const struct fw_core *c)
{
    uint8_t a = c->ho.axis;
    return (axis_cfg(c)->flags & FCP_AXIS_FLAG_HOME_TO_MAX) ? HAL_IN_LIMIT_MAX(a) : HAL_IN_LIMIT_MIN(a);
}

uint32_t homing_switch(const struct fw_core *c)
{
    return homing_active(c) ? home_bit(c) : 0u;
}

static uint32_t backoff_um(const struct fw_core *c)
{
    uint32_t b = axis_cfg(c)->home_backoff_um;
    return b < HOMING_MIN_BACKOFF_UM ? HOMING_MIN_BACKOFF_UM : b;
}

static uint64_t now_us(const struct fw_core *c)
{
    return c->hal->clock_us(c->hal->ctx);
}

/* HOMED for `axis` with its commanded position now. */
static void homed_event(struct fw_core *c, uint8_t axis, uint8_t result)
{
    ev_homed(c, axis, result, motion_position_um(c, axis));
}

/* HOMED(result 1), and the fault for the machine. */
static struct fw_report fail(struct fw_core *c, int32_t detail)
{
    uint8_t a = c->ho.axis;
    homed_event(c, a, 1);
    return fw_report_fault(FCP_FAULT_HOMING_FAILED, a, detail, true);
}

/* Steps from `from` by `dist_um` toward the home switch (negative: away), clamped to int32. */
static int32_t toward_switch(const struct fw_core *c, int32_t from, int64_t dist_um)
{
    int64_t toward = (axis_cfg(c)->flags & FCP_AXIS_FLAG_HOME_TO_MAX) ? 1 : -1;
    int64_t to = (int64_t)from + (int64_t)config_um_to_steps(&c->cfg, c->ho.axis, (int32_t)dist_um) * toward;
    return (int32_t)(to > INT32_MAX ? INT32_MAX : (to < INT32_MIN ? INT32_MIN : to));
}

/* Move to `to` (steps) at `speed`; `watch`: decelerate at the first sample with the home switch pressed. */
static struct fw_report move_to(struct fw_core *c, uint8_t phase, int32_t to, uint32_t speed, bool watch)
{
    struct homing *ho = &c->ho;
    const fcp_configure_axis_msg_t *ax = axis_cfg(c);
    motion_job_defaults(c);
    c->st.job.halt_mask &= ~home_bit(c);
    c->st.job.stop_mask = watch ? home_bit(c) : 0;
    c->st.job.touch_axis = ho->axis;
    ho->phase = phase;
    ho->touched = false;
    if (!motion_plan_axis(c, ho->axis, to, speed, ax->max_accel_um_s2)) {
        return fw_report_fault(FCP_FAULT_INTERNAL, ho->axis, to, true);
    }
    stepper_start(c);
    return fw_report_none();
}

/* Move `dist_um` toward the home switch (negative: away) from where the axis is. */
static struct fw_report move(struct fw_core *c, uint8_t phase, int64_t dist_um, uint32_t speed, bool watch)
{
    return move_to(c, phase, toward_switch(c, c->st.pos[c->ho.axis], dist_um), speed, watch);
}

/* Wait at rest until the switch has been stable HOMING_DEBOUNCE_US, then judge it in `phase`'s poll step. */
static void wait_rest(struct fw_core *c, uint8_t phase)
{
    c->ho.phase = phase;
    c->ho.wait_until = now_us(c) + HOMING_DEBOUNCE_US;
}

static struct fw_report next_axis(struct fw_core *c);

static struct fw_report start_axis(struct fw_core *c)
{
    struct homing *ho = &c->ho;
    const fcp_configure_axis_msg_t *ax = axis_cfg(c);
    if (!(ax->flags & FCP_AXIS_FLAG_LIMITS_FITTED)) {
        c->st.pos[ho->axis] = config_um_to_steps(&c->cfg, ho->axis, ax->home_position_um);
        c->sm.homed |= (uint8_t)(1u << ho->axis);
        homed_event(c, ho->axis, 0);
        return next_axis(c);
    }
    if (inputs_asserted(c) & home_bit(c)) {
        return move(c, HOMING_CLEAR, -(int64_t)backoff_um(c), ax->home_fast_um_s, false);
    }
    int64_t span = (int64_t)ax->travel_max_um - ax->travel_min_um;
    return move(c, HOMING_SEEK, span + span / 10, ax->home_fast_um_s, true); /* PROTOCOL.md 4.4: travel + 10 % */
}

/* Start the lowest pending axis, or end the sequence: the machine then settles UNHOMED/IDLE. */
static struct fw_report next_axis(struct fw_core *c)
{
    struct homing *ho = &c->ho;
    while (ho->pending != 0) {
        uint8_t a = 0;
        while (!(ho->pending & (1u << a))) {
            a++;
        }
        ho->pending &= (uint8_t)~(1u << a);
        ho->axis = a;
        return start_axis(c);
    }
    ho->phase = HOMING_IDLE;
    return fw_report_settle();
}

fcp_err_t homing_start(struct fw_core *c, uint8_t mask, fcp_diag_t *diag)
{
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if ((mask & (1u << a)) && (a >= c->hal->axis_count || !(c->cfg.configured & (1u << a)))) {
            diag->field = 0;
            diag->detail = (int32_t)a;
            return FCP_ERR_AXIS_UNCONFIGURED;
        }
    }
    if (stepper_busy(&c->st) || c->mo.stage != MOTION_NONE) {
        return FCP_ERR_BUSY;
    }
    c->sm.homed &= (uint8_t)~mask;
    c->ho.pending = mask;
    return FCP_ERR_OK;
}

struct fw_report homing_begin(struct fw_core *c)
{
    return next_axis(c);
}

void homing_on_touch(struct fw_core *c, int32_t pos)
{
    struct homing *ho = &c->ho;
    if ((ho->phase == HOMING_SEEK || ho->phase == HOMING_APPROACH) && !ho->touched) {
        ho->touched = true;
        ho->latch = pos;
    }
}

struct fw_report homing_on_done(struct fw_core *c, uint16_t flags)
{
    struct homing *ho = &c->ho;
    const fcp_configure_axis_msg_t *ax = axis_cfg(c);
    (void)flags;
    switch (ho->phase) {
    case HOMING_CLEAR:
        wait_rest(c, HOMING_CLEAR_WAIT);
        break;
    case HOMING_SEEK:
        if (!ho->touched) {
            return fail(c, HOMING_NOT_FOUND);
        }
        return move(c, HOMING_BACKOFF, -(int64_t)backoff_um(c), ax->home_fast_um_s, false);
    case HOMING_BACKOFF:
        wait_rest(c, HOMING_BACKOFF_WAIT);
        break;
    case HOMING_APPROACH:
        if (!ho->touched) {
            return fail(c, HOMING_NOT_FOUND_SLOW);
        }
        wait_rest(c, HOMING_CONFIRM);
        break;
    case HOMING_RELEASE:
        wait_rest(c, HOMING_RELEASE_WAIT);
        break;
    default:
        break;
    }
    return fw_report_none();
}

struct fw_report homing_poll(struct fw_core *c)
{
    struct homing *ho = &c->ho;
    if (ho->phase != HOMING_CLEAR_WAIT && ho->phase != HOMING_BACKOFF_WAIT && ho->phase != HOMING_CONFIRM &&
        ho->phase != HOMING_RELEASE_WAIT) {
        return fw_report_none();
    }
    uint64_t now = now_us(c);
    if (now < ho->wait_until ||
        (!inputs_stable(c, home_bit(c), HOMING_DEBOUNCE_US) && now < ho->wait_until + HOMING_SETTLE_TIMEOUT_US)) {
        return fw_report_none();
    }
    bool pressed = (inputs_debounced(c) & home_bit(c)) != 0;
    const fcp_configure_axis_msg_t *ax = axis_cfg(c);
    switch (ho->phase) {
    case HOMING_CLEAR_WAIT:
        return pressed ? fail(c, HOMING_STUCK_AT_START) : start_axis(c);
    case HOMING_BACKOFF_WAIT:
        if (pressed) {
            return fail(c, HOMING_STUCK_BACKOFF);
        }
        return move(c, HOMING_APPROACH, 2 * (int64_t)backoff_um(c) + HOMING_MARGIN_UM, ax->home_slow_um_s, true);
    case HOMING_CONFIRM: {
        if (!pressed) {
            return fail(c, HOMING_BOUNCE);
        }
        /* The stepper is idle: the position may be rewritten. */
        int32_t home = config_um_to_steps(&c->cfg, ho->axis, ax->home_position_um);
        c->st.pos[ho->axis] = home + (c->st.pos[ho->axis] - ho->latch);
        return move_to(c, HOMING_RELEASE, toward_switch(c, home, -(int64_t)backoff_um(c)), ax->home_fast_um_s, false);
    }
    default: /* HOMING_RELEASE_WAIT */
        if (pressed) {
            return fail(c, HOMING_STUCK_RELEASE);
        }
        c->sm.homed |= (uint8_t)(1u << ho->axis);
        homed_event(c, ho->axis, 0);
        return next_axis(c);
    }
}

void homing_abort(struct fw_core *c)
{
    struct homing *ho = &c->ho;
    if (ho->phase == HOMING_IDLE) {
        return;
    }
    ho->phase = HOMING_IDLE;
    ho->pending = 0;
    if (stepper_busy(&c->st)) {
        stepper_stop_request(&c->st);
    }
}
