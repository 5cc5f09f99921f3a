/* events.c — fill and queue the protocol's events (MOVE_DONE, HOMED, TRIGGER_FIRED, LIMIT_HIT, FAULT, ...).
 * SPDX-License-Identifier: MIT
 * A leaf above the link: the callers hand in what the event reports, events.c only builds and queues it. */
#include "fwcore/events.h"

#include "fwcore/core.h"

static uint64_t now_us(const struct fw_core *c)
{
    return c->hal->clock_us(c->hal->ctx);
}

void ev_state_changed(struct fw_core *c, uint8_t old_state, uint8_t new_state)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_STATE_CHANGED, 0);
    m.u.state_changed.old_state = old_state;
    m.u.state_changed.new_state = new_state;
    m.u.state_changed.time_us = now_us(c);
    link_event(c, &m);
}

void ev_fault(struct fw_core *c, uint8_t fault, uint8_t axis, int32_t detail)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_FAULT, 0);
    m.u.fault.fault = fault;
    m.u.fault.axis = axis;
    m.u.fault.detail = detail;
    m.u.fault.time_us = now_us(c);
    link_event(c, &m);
}

void ev_move_done(struct fw_core *c, uint16_t move_id, uint8_t result, uint8_t queue_depth,
                  const int32_t position_um[HAL_MAX_AXES])
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_MOVE_DONE, 0);
    m.u.move_done.move_id = move_id;
    m.u.move_done.result = result;
    m.u.move_done.queue_depth = queue_depth;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        m.u.move_done.position_um[a] = position_um[a];
    }
    m.u.move_done.time_us = now_us(c);
    link_event(c, &m);
}

void ev_homed(struct fw_core *c, uint8_t axis, uint8_t result, int32_t position_um)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HOMED, 0);
    m.u.homed.axis = axis;
    m.u.homed.result = result;
    m.u.homed.position_um = position_um;
    m.u.homed.time_us = now_us(c);
    link_event(c, &m);
}

void ev_trigger_fired(struct fw_core *c, uint16_t move_id, uint16_t index, uint16_t count, uint64_t time_us)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_TRIGGER_FIRED, 0);
    m.u.trigger_fired.move_id = move_id;
    m.u.trigger_fired.index = index;
    m.u.trigger_fired.count = count;
    m.u.trigger_fired.time_us = time_us;
    link_event(c, &m);
}

void ev_limit_hit(struct fw_core *c, uint8_t axis, uint8_t side, int32_t pos_steps, uint64_t time_us)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_LIMIT_HIT, 0);
    m.u.limit_hit.axis = axis;
    m.u.limit_hit.side = side;
    m.u.limit_hit.position_um = config_steps_to_um(&c->cfg, axis, pos_steps);
    m.u.limit_hit.time_us = time_us;
    link_event(c, &m);
}

void ev_watchdog_expired(struct fw_core *c, uint16_t timeout_ms)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_WATCHDOG_EXPIRED, 0);
    m.u.watchdog_expired.timeout_ms = timeout_ms;
    m.u.watchdog_expired.time_us = now_us(c);
    link_event(c, &m);
}

void ev_queue_low(struct fw_core *c, uint8_t queue_depth, uint8_t queue_free)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_QUEUE_LOW, 0);
    m.u.queue_low.queue_depth = queue_depth;
    m.u.queue_low.queue_free = queue_free;
    m.u.queue_low.time_us = now_us(c);
    link_event(c, &m);
}
