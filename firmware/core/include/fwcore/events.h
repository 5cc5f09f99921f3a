/* events.h — builders for the protocol's asynchronous events (each fills the message and queues it on the link).
 * SPDX-License-Identifier: MIT
 * Main loop only. Device timestamps are hal clock_us() at the call unless given. */
#ifndef FWCORE_EVENTS_H
#define FWCORE_EVENTS_H

#include <stdint.h>

#include "hal.h"

struct fw_core;

/** STATE_CHANGED old -> new. */
void ev_state_changed(struct fw_core *c, uint8_t old_state, uint8_t new_state);
/** FAULT with code, axis (FCP_NONE_U8 if none) and detail. */
void ev_fault(struct fw_core *c, uint8_t fault, uint8_t axis, int32_t detail);
/** MOVE_DONE of move `move_id` with result FCP_MOVE_*, the queue depth and the commanded positions after it. */
void ev_move_done(struct fw_core *c, uint16_t move_id, uint8_t result, uint8_t queue_depth,
                  const int32_t position_um[HAL_MAX_AXES]);
/** HOMED of `axis`: result 0 homed, 1 failed; its commanded position then. */
void ev_homed(struct fw_core *c, uint8_t axis, uint8_t result, int32_t position_um);
/** TRIGGER_FIRED: pulse `index` of `count` of move `move_id` (FCP_MOVE_ID_NONE for TRIGGER), rising edge time. */
void ev_trigger_fired(struct fw_core *c, uint16_t move_id, uint16_t index, uint16_t count, uint64_t time_us);
/** LIMIT_HIT: axis, side (0 min, 1 max), position when it closed (steps of that axis), time. */
void ev_limit_hit(struct fw_core *c, uint8_t axis, uint8_t side, int32_t pos_steps, uint64_t time_us);
/** WATCHDOG_EXPIRED with the timeout that expired. */
void ev_watchdog_expired(struct fw_core *c, uint16_t timeout_ms);
/** QUEUE_LOW with the queue's depth and free slots now. */
void ev_queue_low(struct fw_core *c, uint8_t queue_depth, uint8_t queue_free);

#endif /* FWCORE_EVENTS_H */
