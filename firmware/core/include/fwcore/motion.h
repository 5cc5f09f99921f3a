/* motion.h — MOVE and TRIGGER execution: soft limits, bounded motion queue, backlash approach, settle, trigger.
 * SPDX-License-Identifier: MIT
 *
 * A MOVE is checked completely when it arrives (axes configured, targets inside the soft limits, speed caps
 * plannable); it then starts at once (IDLE) or waits in the queue (MOVING; QUEUE_FULL when all MOTION_QUEUE slots
 * are taken). Every move starts and ends at rest and follows a straight line: all axes share one normalised
 * trapezoid (same start, same acceleration and cruise phases, same end), scaled so that no axis exceeds the
 * smaller of its limit and the move's cap and the axes together stay below FW_MAX_AGGREGATE_RATE steps/s
 * (motion_plan_line). Backlash: an axis with backlash_um > 0 whose move would end travelling against its
 * approach direction (APPROACH_FROM_MAX: the final approach moves toward -x, else toward +x) first goes
 * backlash_um past the target (clamped to the soft limits), then all such axes approach the target together.
 * After the last step: the largest settle_us of the move's axes, then the trigger pulses if requested, then
 * MOVE_DONE and the next queued move. QUEUE_LOW is sent when taking a move from the queue leaves exactly
 * QUEUE_LOW_MARK moves waiting.
 * STOP empties the queue and decelerates (MOVE_DONE STOPPED for the running move); faults and e-stop empty the
 * queue and abort (MOVE_DONE ABORTED for the running move). Queued moves that never ran get no MOVE_DONE
 * (PROTOCOL.md 4.4): the host knows them gone from the STOPPED/ABORTED of the running one. Main loop only.
 */
#ifndef FWCORE_MOTION_H
#define FWCORE_MOTION_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/messages.h"
#include "fwcore/report.h"
#include "hal.h"

/** Motion queue slots (moves waiting behind the running one). */
#define MOTION_QUEUE 16u

/** What the running job is. */
enum motion_stage {
    MOTION_NONE = 0,  /**< nothing runs */
    MOTION_OVERSHOOT, /**< a move's first segment (axes going past the target for the backlash approach) */
    MOTION_FINAL,     /**< a move's last segment, settle and trigger */
    MOTION_TRIGGER    /**< a TRIGGER request's pulses */
};

/** Motion state (main loop only). */
struct motion {
    fcp_move_msg_t queue[MOTION_QUEUE];
    uint8_t q_head, q_count;
    fcp_move_msg_t cur;           /**< the running move */
    uint8_t stage;                /**< enum motion_stage */
    uint8_t approach_mask;        /**< axes of cur that still need the approach segment */
    bool stopping;                /**< STOP received: finish with STOPPED, flush the queue */
    uint16_t trig_count;          /**< pulses of the running job (for TRIGGER_FIRED.count) */
    int32_t target[HAL_MAX_AXES]; /**< cur's targets in steps */
};

struct fw_core;

/** Empty queue, nothing running. */
void motion_init(struct fw_core *c);
/** MOVE request: check, then queue it behind the running move, or set *start when nothing runs (the machine
 *  then enters MOVING and calls motion_start with the same move). rsp = MOVE_QUEUED. Errors per PROTOCOL.md
 *  (diag names the field). */
fcp_err_t motion_submit(struct fw_core *c, const fcp_move_msg_t *m, fcp_move_queued_msg_t *rsp, fcp_diag_t *diag,
                        bool *start);
/** Start move `m` (accepted by motion_submit) now. Reports SETTLE if it is over at once, FAULT if unplannable. */
struct fw_report motion_start(struct fw_core *c, const fcp_move_msg_t *m);
/** TRIGGER request (no motion): start the pulses. Errors: NOT_SUPPORTED (no trigger output), BUSY. */
fcp_err_t motion_trigger(struct fw_core *c, const fcp_trigger_msg_t *t);
/** The stepper's job finished (notice flags). Reports SETTLE when the last move is over (MOVE_DONE sent). */
struct fw_report motion_on_done(struct fw_core *c, uint16_t flags);
/** STOP: empty the queue, decelerate the running move, then MOVE_DONE STOPPED for it. */
void motion_stop(struct fw_core *c);
/** Fault or e-stop (stepping already halted or decelerating): empty the queue, MOVE_DONE ABORTED for the running
 *  move (at once if halted, when at rest if decelerating). */
void motion_abort(struct fw_core *c);
/** Move id running now, FCP_MOVE_ID_NONE if none. */
uint16_t motion_current_id(const struct fw_core *c);
/** Moves waiting (not counting the running one). */
uint8_t motion_queue_depth(const struct fw_core *c);
/** Free queue slots. */
uint8_t motion_queue_free(const struct fw_core *c);
/** Position of axis a in micrometres (0 for an unconfigured axis). */
int32_t motion_position_um(const struct fw_core *c, unsigned a);
/** Fill the stepper job's common fields for motion: halt inputs, no stop inputs, no settle, no trigger. */
void motion_job_defaults(struct fw_core *c);
/** Plan axis a of the stepper job from its position to `to` (steps) at v (um/s) and acc (um/s^2).
 *  Returns false if the profile cannot be planned (the axis is then left out). */
bool motion_plan_axis(struct fw_core *c, unsigned a, int32_t to, uint32_t v_um_s, uint32_t acc_um_s2);
/** Plan the axes of `mask` from their positions to `to` (steps) along a straight line, each limited by v[a]
 *  (um/s) and acc[a] (um/s^2). Returns false if a profile cannot be planned. */
bool motion_plan_line(struct fw_core *c, uint8_t mask, const int32_t to[HAL_MAX_AXES],
                      const uint32_t v_um_s[HAL_MAX_AXES], const uint32_t acc_um_s2[HAL_MAX_AXES]);

#endif /* FWCORE_MOTION_H */
