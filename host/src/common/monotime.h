/* SPDX-License-Identifier: MIT */
/* CLOCK_MONOTONIC time in microseconds and condition-variable waits against monotonic deadlines. */
#ifndef FILTERCAM_SRC_COMMON_MONOTIME_H
#define FILTERCAM_SRC_COMMON_MONOTIME_H

#include <pthread.h>
#include <stdint.h>

/* Host CLOCK_MONOTONIC now, in microseconds. */
int64_t fc_mono_us(void);

/* Host CLOCK_MONOTONIC now, in nanoseconds (the clock of V4L2 and GPIO edge timestamps). */
int64_t fc_mono_ns(void);

/* Deadline timeout_ms from now; timeout_ms < 0 gives INT64_MAX (forever). */
int64_t fc_deadline_us(int timeout_ms);

/* Milliseconds left until deadline_us, at least 0; -1 when the deadline is forever. */
int fc_ms_left(int64_t deadline_us);

/* Initialise a condition variable that waits on CLOCK_MONOTONIC. Returns 0 or an errno value. */
int fc_cond_init_mono(pthread_cond_t *cv);

/* Wait on cv until signalled or deadline_us (monotonic) passes; returns 0, or ETIMEDOUT once it has passed. */
int fc_cond_wait_until(pthread_cond_t *cv, pthread_mutex_t *mu, int64_t deadline_us);

#endif
