/* vclock: the simulator's virtual clock (ns) and its timer slots; fast (event-driven) or paced to CLOCK_MONOTONIC.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_VCLOCK_H
#define FCSIM_VCLOCK_H

#include <stdbool.h>
#include <stdint.h>

/** Timer slots of one machine; each is armed at one absolute virtual time or disarmed. */
enum vclock_timer {
    VCLOCK_STEP = 0, /**< the firmware's step timer (fires fw_core_step_isr) */
    VCLOCK_LOOP,     /**< next run of the firmware main loop (fw_core_poll) */
    VCLOCK_FAULT,    /**< the earliest scheduled fault */
    VCLOCK_CPU,      /**< a CPU state change: boot completes, a requested reset / detach happens */
    VCLOCK_COUNT
};

/** Virtual clock state. */
struct vclock {
    uint64_t now_ns;        /**< virtual time */
    bool realtime;          /**< pace to CLOCK_MONOTONIC */
    uint64_t wall_epoch_ns; /**< CLOCK_MONOTONIC at virtual time 0 (realtime mode) */
    bool armed[VCLOCK_COUNT];
    uint64_t at_ns[VCLOCK_COUNT];
};

/** Start the clock at virtual 0 (realtime: now on CLOCK_MONOTONIC). */
void vclock_init(struct vclock *c, bool realtime);

/** CLOCK_MONOTONIC in ns. */
uint64_t vclock_wall_ns(void);

/** Realtime mode: the virtual time the wall clock has reached (never less than now_ns). Fast mode: now_ns. */
uint64_t vclock_wall_target(const struct vclock *c);

/** Arm slot `t` at absolute virtual time `at_ns` (a time in the past fires at the next opportunity). */
void vclock_arm(struct vclock *c, enum vclock_timer t, uint64_t at_ns);

/** Disarm slot `t`. */
void vclock_disarm(struct vclock *c, enum vclock_timer t);

/** The earliest armed slot (ties: lowest slot number) into *t and *at_ns; false if none is armed. */
bool vclock_next(const struct vclock *c, enum vclock_timer *t, uint64_t *at_ns);

/** The earliest armed slot among those in bit mask `mask` (bit = 1 << slot); false if none. */
bool vclock_next_of(const struct vclock *c, unsigned mask, enum vclock_timer *t, uint64_t *at_ns);

/** Move virtual time forward to `at_ns` (never backward). */
void vclock_set(struct vclock *c, uint64_t at_ns);

#endif
