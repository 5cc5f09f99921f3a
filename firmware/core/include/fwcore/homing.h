/* homing.h — HOME: per axis, in ascending index order, find the switch at the homing end and set the position.
 * SPDX-License-Identifier: MIT
 *
 * Sequence for an axis with limit switches fitted (b = max(home_backoff_um, HOMING_MIN_BACKOFF_UM)):
 *   CLEAR     if the home switch is already pressed: move b away from it; still pressed -> fault (stuck)
 *   SEEK      move toward the switch at home_fast_um_s, at most |travel_max_um - travel_min_um| + 10 %;
 *             the first sample with the switch pressed starts a deceleration; never pressed -> fault (not found)
 *   BACKOFF   move b away at home_fast_um_s; wait HOMING_DEBOUNCE_US at rest; still pressed -> fault (stuck)
 *   APPROACH  move toward the switch at home_slow_um_s, at most 2 b + HOMING_MARGIN_UM; the position at the first
 *             pressed sample is the switch point; never pressed -> fault (not found)
 *   CONFIRM   at rest, the switch must read pressed after HOMING_DEBOUNCE_US (a contact bounce or a noise spike
 *             that latched the switch point -> fault)
 *   RELEASE   position := home_position_um + (position - switch point); move to home_position_um + b (away
 *             from the switch); wait HOMING_DEBOUNCE_US; still pressed -> fault (stuck); HOMED(result 0) with
 *             position home_position_um + b (or - b when homing toward max)
 * Failure: HOMED(result 1) and fault HOMING_FAILED with detail enum homing_detail. During homing every other
 * fitted limit switch, the e-stop, the driver-fault and the power inputs halt at once as in any motion.
 * An axis without LIMITS_FITTED is homed by declaring its current position to be home_position_um.
 * Switch levels are debounced for the stuck/confirm checks (a switch must read the same for HOMING_DEBOUNCE_US);
 * the touch itself acts on the first pressed sample, taken at every step interrupt. Main loop only.
 */
#ifndef FWCORE_HOMING_H
#define FWCORE_HOMING_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/codes.h"
#include "fwcore/report.h"

#define HOMING_MIN_BACKOFF_UM 500u  /**< back-off used when home_backoff_um is smaller */
#define HOMING_MARGIN_UM      1000u /**< extra search distance of the slow approach beyond 2 b */
#define HOMING_DEBOUNCE_US    2000u /**< a switch level counts once stable this long */

/** FAULT.detail of HOMING_FAILED. */
enum homing_detail {
    HOMING_STUCK_AT_START = 1, /**< pressed before homing and still pressed after moving away */
    HOMING_NOT_FOUND = 2,      /**< no switch within the travel span (seek) */
    HOMING_STUCK_BACKOFF = 3,  /**< still pressed after backing off */
    HOMING_NOT_FOUND_SLOW = 4, /**< no switch during the slow approach */
    HOMING_BOUNCE = 5,         /**< switch not pressed at rest after the slow touch */
    HOMING_STUCK_RELEASE = 6   /**< still pressed after the final back-off */
};

/** Phases of one axis. */
enum homing_phase {
    HOMING_IDLE = 0,
    HOMING_CLEAR,
    HOMING_SEEK,
    HOMING_BACKOFF,
    HOMING_BACKOFF_WAIT,
    HOMING_APPROACH,
    HOMING_CONFIRM,
    HOMING_RELEASE,
    HOMING_RELEASE_WAIT,
    HOMING_CLEAR_WAIT
};

/** Homing state (main loop only). */
struct homing {
    uint8_t pending;     /**< axes still to home (bit a) */
    uint8_t axis;        /**< axis being homed */
    uint8_t phase;       /**< enum homing_phase */
    bool touched;        /**< the switch was seen pressed during the current motion */
    int32_t latch;       /**< position at the touch (steps) */
    uint64_t wait_until; /**< device time a debounce wait ends */
};

struct fw_core;

/** Reset to idle. */
void homing_init(struct fw_core *c);
/** HOME request for `mask`: check it (configured axes, nothing moving) and arm the sequence; the machine then
 *  enters HOMING and calls homing_begin. Errors: AXIS_UNCONFIGURED, BUSY. */
fcp_err_t homing_start(struct fw_core *c, uint8_t mask, fcp_diag_t *diag);
/** Start the armed sequence (first axis). Reports SETTLE if it is over at once (no axis with limit switches). */
struct fw_report homing_begin(struct fw_core *c);
/** True while a homing sequence runs. */
bool homing_active(const struct fw_core *c);
/** Stepper job finished. Reports the sequence's failure (HOMED result 1 is already sent) or its end. */
struct fw_report homing_on_done(struct fw_core *c, uint16_t flags);
/** The homing switch was seen pressed at position `pos`. */
void homing_on_touch(struct fw_core *c, int32_t pos);
/** The home switch input of the axis being homed (0 when not homing). */
uint32_t homing_switch(const struct fw_core *c);
/** Debounce waits, and what follows them. Reports as homing_on_done. */
struct fw_report homing_poll(struct fw_core *c);
/** STOP (the caller then leaves HOMING for UNHOMED) or fault/e-stop (state already changed): end the sequence. */
void homing_abort(struct fw_core *c);

#endif /* FWCORE_HOMING_H */
