/* thal.h — test HAL for the firmware core: virtual clock, step ISR fired at the armed ticks, axes integrating
 * step pulses, limit switches (NO/NC, bounce, stuck, missing), NOR flash with power-cut injection, link buffers.
 * SPDX-License-Identifier: MIT
 *
 * Deterministic and single-threaded: virtual time advances only in thal_run(); the step interrupt runs at exactly
 * the tick it was armed for (plus an optional injected latency), the main loop (fw_core_poll) every poll_ticks.
 * Every step pulse is logged with its tick, so tests compare step times with the analytic profile.
 * Usable by anything that wants to drive a struct fw_core without hardware (it has no dependency on the tests).
 */
#ifndef TESTS_FIRMWARE_THAL_H
#define TESTS_FIRMWARE_THAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fwcore/core.h"
#include "hal.h"

#define THAL_SLOT_SIZE 1024u
#define THAL_HOST_BUF  65536u

/** One logged step pulse. */
struct thal_step {
    uint64_t tick; /**< virtual tick of the pulse */
    uint8_t axis;
    int8_t dir; /**< +1 / -1 (direction pin when the pulse came) */
};

/** One limit switch of the model. */
struct thal_switch {
    bool present;
    bool active_low;        /**< electrical level when pressed is LOW (configure LIMIT_ACTIVE_LOW accordingly) */
    int64_t at;             /**< pressed when the axis position (steps) is <= at (min side) / >= at (max side) */
    uint64_t bounce_ticks;  /**< after each physical change the level chatters this long */
    bool stuck;             /**< reads pressed whatever the position */
    bool missing;           /**< never reads pressed */
    bool pressed;           /**< physical state (updated on every step) */
    uint64_t chatter_until; /**< the level is random before this tick (set on each physical change) */
};

/** One logged output change. */
struct thal_edge {
    uint64_t tick;
    uint8_t out;
    bool level;
};

/** The test HAL and its simulated world. */
struct thal {
    struct hal_ops ops;
    struct fw_core *core;
    uint64_t now; /**< virtual time, ticks */
    uint32_t hz;
    bool armed;
    uint64_t armed_at;
    uint64_t isr_latency; /**< ticks added to timer_now() inside the interrupt (overrun tests) */
    uint64_t poll_ticks;  /**< virtual main-loop period */
    uint64_t next_poll;
    uint32_t max_arm_ahead; /**< largest timer_arm delay seen (HAL contract: <= 2^30) */
    /* axes */
    int64_t pos[HAL_MAX_AXES];
    bool dir[HAL_MAX_AXES];
    struct thal_switch sw[HAL_MAX_AXES][2]; /**< [axis][0 min, 1 max] */
    struct thal_step *log;
    size_t log_len, log_cap;
    uint64_t steps_total;
    /* other inputs: raw pin levels of the non-limit HAL_IN_* bits */
    uint32_t pins;
    /* outputs */
    bool out[HAL_OUT_COUNT];
    struct thal_edge edges[4096];
    size_t edges_len;
    /* link */
    uint8_t host[THAL_HOST_BUF]; /**< bytes the device sent, not yet taken by the test */
    size_t host_len;
    size_t tx_limit; /**< max bytes link_tx accepts per call (0 = no limit) */
    /* flash */
    uint8_t flash[HAL_CONFIG_SLOTS][THAL_SLOT_SIZE];
    long cut_after_bytes; /**< >= 0: power fails when this many more bytes were programmed */
    long cut_erase;       /**< >= 0: the next erase is cut after this many bytes */
    bool power_off;       /**< the cut happened: flash ops fail from now on */
    uint32_t rng;
    uint32_t erases, programs;
    /* system */
    int irq_depth;
    int resets, bootloaders;
    int kicks;
    uint64_t stop_tick; /**< virtual time of the first timer_stop() since stops was last set to 0 */
    uint32_t stops;     /**< timer_stop() calls (the core halting the stepper) */
};

/** Fill the HAL for `axes` axes at `hz` ticks/s, all inputs present at their inactive levels (limit switches
 *  absent until configured), trigger/aux/enable outputs present, erased flash, a step log of `log_cap` entries
 *  (NULL log: not logged). */
void thal_init(struct thal *t, unsigned axes, uint32_t hz, struct thal_step *log, size_t log_cap);
/** Attach the core (thal_boot calls fw_core_init). */
int thal_boot(struct thal *t, struct fw_core *core);
/** Run virtual time forward by `ticks`, firing the step interrupt and polling the main loop on the way. */
void thal_run(struct thal *t, uint64_t ticks);
/** Run until the core is idle (no job, no pending output) or `max_ticks` passed; true if idle was reached. */
bool thal_run_idle(struct thal *t, uint64_t max_ticks);
/** Microseconds to ticks. */
uint64_t thal_us(const struct thal *t, uint64_t us);
/** Place a limit switch: axis, side (0 min / 1 max), position (steps), active-low wiring, bounce (ticks). */
void thal_switch(struct thal *t, unsigned axis, unsigned side, int64_t at, bool active_low, uint64_t bounce);
/** Move axis `axis` by hand to physical position `pos` (steps); the switches follow. */
void thal_set_pos(struct thal *t, unsigned axis, int64_t pos);
/** Set or clear raw pin bits (non-limit inputs). */
void thal_pins(struct thal *t, uint32_t set, uint32_t clear);
/** Bytes from the host to the device (all must be accepted). */
void thal_send(struct thal *t, const uint8_t *data, size_t n);

#endif /* TESTS_FIRMWARE_THAL_H */
