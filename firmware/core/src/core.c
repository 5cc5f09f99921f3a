/* core.c — fw_core_init (HAL check, config load, safe outputs) and fw_core_poll (the main-loop order of work).
 * SPDX-License-Identifier: MIT */
#include "fwcore/core.h"

#include <string.h>

#include "fwcore/dispatch.h"
#include "fwcore/events.h"

size_t fw_core_sizeof(void)
{
    return sizeof(struct fw_core);
}

uint8_t fw_core_state(const struct fw_core *c)
{
    return c->sm.state;
}

/* Required members present and constants in range. */
static bool hal_valid(const struct hal_ops *h)
{
    bool fns = h->step && h->set_dir && h->read_inputs && h->set_output && h->timer_now && h->timer_arm &&
               h->timer_stop && h->clock_us && h->link_tx && h->flash_erase && h->flash_program && h->flash_read &&
               h->irq_save && h->irq_restore && h->reset && h->enter_bootloader;
    bool align = h->flash_align == 1 || h->flash_align == 2 || h->flash_align == 4 || h->flash_align == 8;
    return fns && align && h->axis_count >= 2 && h->axis_count <= HAL_MAX_AXES && h->step_timer_hz >= 1000000u &&
           h->step_timer_hz <= 100000000u && h->config_slot_size >= 512u && h->config_slot_size % h->flash_align == 0;
}

/* Write the other snapshot buffer, then publish it: a reader interrupting this sees the previous one whole. */
static void refresh_status(struct fw_core *c)
{
    uint8_t next = (uint8_t)(c->status_cur ^ 1u);
    dispatch_status_payload(c, c->status_snap[next]);
    c->status_cur = next;
}

int fw_core_init(struct fw_core *c, const struct hal_ops *ops)
{
    memset(c, 0, sizeof *c);
    if (ops == NULL || ops->version != HAL_VERSION || ops->size < sizeof(struct hal_ops)) {
        return FW_CORE_INIT_EVERSION;
    }
    if (!hal_valid(ops)) {
        return FW_CORE_INIT_EBADHAL;
    }
    c->hal = ops;
    stepper_init(&c->st);
    link_init(c, dispatch_request, dispatch_status);
    motion_init(c);
    homing_init(c);
    enum store_load_result loaded = store_load(&c->store, ops, &c->cfg);
    inputs_init(c);
    machine_init(c);
    machine_set_state(c, FCP_STATE_UNHOMED);
    if (loaded == STORE_CORRUPT) {
        machine_fault(c, FCP_FAULT_CONFIG_CORRUPT, FCP_NONE_U8, 0, true);
    }
    c->ready = true;
    refresh_status(c);
    return FW_CORE_INIT_OK;
}

/* One notice of the step interrupt. */
static void on_notice(struct fw_core *c, const struct stepper_notice *n)
{
    switch (n->kind) {
    case NOTICE_TRIGGER:
        ev_trigger_fired(c, c->mo.stage == MOTION_TRIGGER ? FCP_MOVE_ID_NONE : motion_current_id(c), n->index,
                         c->mo.trig_count, n->time_us);
        break;
    case NOTICE_DONE:
        machine_report(c, homing_active(c) ? homing_on_done(c, n->index) : motion_on_done(c, n->index));
        break;
    case NOTICE_TOUCH:
        homing_on_touch(c, n->pos);
        break;
    case NOTICE_HALT:
        machine_on_halt(c, n->inputs, n->time_us);
        break;
    case NOTICE_OVERRUN:
        machine_fault(c, FCP_FAULT_OVERRUN, FCP_NONE_U8, (int32_t)n->inputs, true);
        break;
    default:
        break;
    }
}

void fw_core_poll(struct fw_core *c)
{
    if (!c->ready) {
        return;
    }
    const struct hal_ops *h = c->hal;
    if (h->watchdog_kick != NULL) {
        h->watchdog_kick(h->ctx);
    }
    if (c->halt_req) {
        c->halt_req = 0;
        machine_estop(c, true);
    }
    if (c->safety_req) {
        uint32_t irq = h->irq_save(h->ctx);
        uint8_t req = c->safety_req;
        c->safety_req = 0;
        h->irq_restore(h->ctx, irq);
        dispatch_safety(c, req);
    }
    struct stepper_notice n;
    while (stepper_take(&c->st, &n)) {
        on_notice(c, &n);
    }
    if (c->st.lost != c->lost_seen) {
        c->lost_seen = c->st.lost; /* the main loop stalled for a whole ring of notices */
        machine_fault(c, FCP_FAULT_INTERNAL, FCP_NONE_U8, (int32_t)c->lost_seen, true);
    }
    machine_poll_inputs(c);
    machine_report(c, homing_poll(c));
    if (link_poll(c)) {
        machine_host_alive(c);
    }
    if (machine_poll(c)) {
        (void)fw_core_init(c, h);
    }
    refresh_status(c);
}

bool fw_core_safety_request(struct fw_core *c, uint8_t request_id)
{
    uint8_t bit = request_id == FCP_MSG_ESTOP ? FW_SAFETY_ESTOP : request_id == FCP_MSG_STOP ? FW_SAFETY_STOP : 0u;
    if (bit == 0u || !c->ready) {
        return false;
    }
    uint32_t irq = c->hal->irq_save(c->hal->ctx);
    c->safety_req = (uint8_t)(c->safety_req | bit);
    c->hal->irq_restore(c->hal->ctx, irq);
    return true;
}

const uint8_t *fw_core_status_snapshot(const struct fw_core *c)
{
    return c->status_snap[c->status_cur];
}

void fw_core_input_isr(struct fw_core *c)
{
    if (c->ready && (inputs_sample(c) & HAL_IN_ESTOP)) {
        stepper_halt(c);
        c->halt_req = 1;
    }
}

bool fw_core_idle(const struct fw_core *c, uint64_t *next_us)
{
    uint64_t next = UINT64_MAX;
    const struct machine *sm = &c->sm;
    if (sm->watchdog_ms != 0 && !sm->watchdog_fired) {
        next = sm->last_request_us + 1000u * (uint64_t)sm->watchdog_ms;
    }
    for (unsigned b = 0; b < INPUTS_BITS; b++) {
        if ((c->in.raw ^ c->in.debounced) & (1u << b)) {
            uint64_t t = c->in.changed_us[b] + INPUTS_DEBOUNCE_US;
            next = t < next ? t : next;
        }
    }
    bool settling = (c->in.raw ^ c->in.debounced) != 0 || c->safety_req != 0; /* a debounce must run to its end */
    if (link_rx_times_out(c) && c->link.stream.n != 0) {
        uint64_t t = c->link.rx_last_us + LINK_RX_TIMEOUT_US; /* a partial frame times out */
        next = t < next ? t : next;
    }
    bool waiting = settling || c->ho.phase == HOMING_CLEAR_WAIT || c->ho.phase == HOMING_BACKOFF_WAIT ||
                   c->ho.phase == HOMING_CONFIRM || c->ho.phase == HOMING_RELEASE_WAIT;
    if (waiting) {
        next = c->ho.wait_until < next ? c->ho.wait_until : next;
    }
    if (next_us != NULL) {
        *next_us = next;
    }
    return c->ready && !stepper_busy(&c->st) && c->st.head == c->st.tail && link_tx_pending(&c->link) == 0 &&
           link_rx_pending(&c->link) == 0 && !c->link.rx_more && link_events_pending(&c->link) == 0 &&
           sm->reboot == MACHINE_REBOOT_NONE && !waiting && c->halt_req == 0;
}
