/* stepper.h — the step-timer interrupt: runs one job (motion of up to 4 axes, settle wait, trigger pulses).
 * SPDX-License-Identifier: MIT
 *
 * A job is prepared by the main loop in `struct stepper_job` and started with stepper_start(). From then on the
 * interrupt (fw_core_step_isr) owns the generators and walks through the phases
 *     MOTION (axes stepping, inputs sampled at every interrupt) -> SETTLE (wait) -> PULSE_HIGH/PULSE_LOW (x count)
 * and finally posts NOTICE_DONE and goes IDLE. Everything the interrupt has to tell the main loop goes through a
 * single-producer single-consumer ring of notices (interrupt writes `head`, main loop writes `tail`).
 *
 * Sharing rules (interrupt = fw_core_step_isr; main = fw_core_poll and everything it calls):
 *   job          written by main only while phase == STEPPER_IDLE; read by the interrupt while running.
 *   gen, next_abs, t0, deadline, wait_left, pulse, stopping, touched
 *                owned by the interrupt while running; main writes them only in stepper_start (timer not armed).
 *   pos          volatile int32 (one aligned word: atomic on Cortex-M): written by the interrupt while running,
 *                by main only while idle (inside irq_save); main reads it at any time.
 *   phase, running
 *                volatile, written by the interrupt; main writes them only in stepper_start/stepper_halt inside
 *                irq_save (the interrupt cannot run then).
 *   stop_req     volatile, set by main, consumed by the interrupt (a lost race only delays a stop by one step).
 *   ring/head    interrupt writes the entry, then a signal fence, then head; main reads head, then the entry.
 *   tail         main only. lost: interrupt only (counts notices dropped because the ring was full).
 *
 * Maximum step rate: see stepper.c (documented with the measured cost of one interrupt, bench/firmware).
 */
#ifndef FWCORE_STEPPER_H
#define FWCORE_STEPPER_H

#include "fwcore/profile.h"
#include "hal.h"

/** Notices the ring holds (power of two). A trigger burst posts one per pulse; the main loop drains each poll. */
#define STEPPER_NOTICES    64u
/** Longest single timer_arm delay the stepper uses for waits (the HAL allows up to 2^30). */
#define STEPPER_WAIT_CHUNK (1u << 29)
/** Lead time between stepper_start and the job's time origin, in microseconds (covers setting up the job). */
#define STEPPER_LEAD_US    20u

/** Phases of the job. */
enum stepper_phase { STEPPER_IDLE = 0, STEPPER_MOTION, STEPPER_SETTLE, STEPPER_PULSE_HIGH, STEPPER_PULSE_LOW };

/** Kinds of notices. */
enum stepper_notice_kind {
    NOTICE_DONE = 1,    /**< job finished: flags STEPPER_DONE_STOPPED if a stop request or touch cut it short */
    NOTICE_TRIGGER = 2, /**< rising edge of trigger pulse `index`, device time `time_us` */
    NOTICE_HALT = 3,    /**< a halt input was asserted (`inputs`): stepping ended at once, job is IDLE */
    NOTICE_TOUCH = 4,   /**< a stop input was asserted (`inputs`): axis `axis` was at `pos`; deceleration began */
    NOTICE_OVERRUN = 5  /**< the interrupt ran `inputs` ticks after its deadline: halted, job is IDLE */
};
/** NOTICE_DONE flag: the motion was shortened by a stop request or a touch, or settle/pulses were cut. */
#define STEPPER_DONE_STOPPED 1u

/** One notice from the interrupt to the main loop. */
struct stepper_notice {
    uint8_t kind;     /**< enum stepper_notice_kind */
    uint8_t axis;     /**< NOTICE_TOUCH: the job's touch axis */
    uint16_t index;   /**< NOTICE_TRIGGER: pulse number; NOTICE_DONE: flags */
    uint32_t inputs;  /**< NOTICE_HALT / TOUCH: asserted inputs (HAL_IN_* bits); NOTICE_OVERRUN: lateness */
    int32_t pos;      /**< NOTICE_TOUCH: position of `axis` when the input was sampled */
    uint64_t time_us; /**< hal clock_us() when the notice was posted (the rising edge for NOTICE_TRIGGER) */
};

/** What to do: prepared by the main loop (see the sharing rules). */
struct stepper_job {
    uint8_t axis_mask;                 /**< axes that step (profile valid); 0 = no motion */
    int8_t dir[HAL_MAX_AXES];          /**< +1 or -1 per moving axis (position counting direction) */
    uint8_t invert_mask;               /**< bit a: drive axis a's direction pin inverted (INVERT_DIR) */
    struct profile prof[HAL_MAX_AXES]; /**< one planned profile per moving axis */
    uint64_t settle_ticks;             /**< wait after the last step */
    uint64_t trig_interval_ticks;      /**< rising edge to rising edge */
    uint32_t trig_width_ticks;         /**< pulse width */
    uint16_t trig_count;               /**< pulses after settling (0 = none) */
    bool trig_level;                   /**< pin level of an active trigger */
    uint32_t halt_mask;                /**< asserted inputs that halt stepping at once (limits, e-stop...) */
    uint32_t stop_mask;                /**< asserted inputs that start a deceleration (homing switch) */
    uint8_t touch_axis;                /**< axis whose position NOTICE_TOUCH reports */
    uint32_t overrun_ticks;            /**< lateness above which the interrupt halts (NOTICE_OVERRUN) */
};

/** Stepper state; see the sharing rules in the file comment. */
struct stepper {
    struct stepper_job job;
    struct profile_gen gen[HAL_MAX_AXES];
    uint32_t next_abs[HAL_MAX_AXES];
    volatile int32_t pos[HAL_MAX_AXES];
    uint32_t t0;
    uint32_t deadline;
    uint64_t wait_left;
    uint16_t pulse;
    bool stopping;
    uint32_t in_xor;     /**< raw level ^ in_xor = asserted (main sets while idle) */
    uint32_t in_present; /**< inputs that exist (main sets at init) */
    volatile uint8_t phase;
    volatile uint8_t running;
    volatile uint8_t stop_req;
    struct stepper_notice ring[STEPPER_NOTICES];
    volatile uint32_t head;
    uint32_t tail;
    volatile uint32_t lost;
};

struct fw_core;

/** Reset the stepper to idle (init, before any interrupt is enabled). */
void stepper_init(struct stepper *st);
/** Start the job in st->job (phase must be IDLE): direction pins, generators, first interrupt. [MAIN] */
void stepper_start(struct fw_core *c);
/** Ask the running job to decelerate to rest (motion) or to end now (settle, pulses). [MAIN] */
void stepper_stop_request(struct stepper *st);
/** Stop everything at once: no further step, trigger inactive, phase IDLE. Safe from any context. */
void stepper_halt(struct fw_core *c);
/** True while a job runs. */
bool stepper_busy(const struct stepper *st);
/** Take the oldest notice; false if none. [MAIN] */
bool stepper_take(struct stepper *st, struct stepper_notice *out);
/** Timer ticks for a duration in microseconds (64-bit, exact floor). */
uint64_t stepper_us_to_ticks(const struct fw_core *c, uint64_t us);

#endif /* FWCORE_STEPPER_H */
