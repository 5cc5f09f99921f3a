/* trigger_log: the camera trigger output as an observer records it — each pulse's edges and the head position there.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_TRIGGER_LOG_H
#define FCSIM_TRIGGER_LOG_H

#include <stdbool.h>
#include <stdint.h>

#include "fcsim/sim.h"

/** Pulses kept (older ones are forgotten; their count is not). */
#define TRIGGER_LOG_KEEP 16384u

/** The log: a ring of the last TRIGGER_LOG_KEEP pulses. */
struct trigger_log {
    struct fcsim_trigger_pulse *ring; /**< TRIGGER_LOG_KEEP entries */
    uint64_t count;                   /**< pulses started since creation */
    bool high;                        /**< a pulse is in progress */
};

/** Allocate; returns false without memory. */
bool trigger_log_init(struct trigger_log *t);

/** Free. */
void trigger_log_free(struct trigger_log *t);

/** The active edge: a pulse starts at virtual `now_us` / device `device_us` with the head at mm[axes]. */
void trigger_log_start(struct trigger_log *t, uint64_t now_us, uint64_t device_us, const double *mm, unsigned axes);

/** The inactive edge: the pulse in progress ends. */
void trigger_log_end(struct trigger_log *t, uint64_t now_us, const double *mm, unsigned axes);

/** Copy pulses first.. (see fcsim_trigger_log()). */
int trigger_log_copy(const struct trigger_log *t, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap);

#endif
