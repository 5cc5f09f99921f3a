/* A wait deadline on CLOCK_MONOTONIC for the edge readers of both libgpiod generations.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_GPIO_WAIT_H
#define FILTERCAM_GPIO_WAIT_H

#include <stdint.h>
#include <time.h>

typedef struct gpio_deadline {
    int forever;
    int64_t end_ns;
} gpio_deadline;

/** Start a wait of timeout_ms (< 0: forever). */
void gpio_deadline_start(gpio_deadline *d, int32_t timeout_ms);

/** Time left into *ts; returns 0 (ts untouched) for a wait forever. */
int gpio_deadline_left(const gpio_deadline *d, struct timespec *ts);

/** Whether the deadline has passed (never for a wait forever). */
int gpio_deadline_passed(const gpio_deadline *d);

#endif
