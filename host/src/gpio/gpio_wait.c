/* A wait deadline on CLOCK_MONOTONIC for the edge readers of both libgpiod generations.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gpio/gpio_wait.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void gpio_deadline_start(gpio_deadline *d, int32_t timeout_ms)
{
    d->forever = timeout_ms < 0;
    d->end_ns = now_ns() + (int64_t)(timeout_ms < 0 ? 0 : timeout_ms) * 1000000;
}

int gpio_deadline_left(const gpio_deadline *d, struct timespec *ts)
{
    if (d->forever) {
        return 0;
    }
    int64_t left = d->end_ns - now_ns();
    if (left < 0) {
        left = 0;
    }
    ts->tv_sec = (time_t)(left / 1000000000);
    ts->tv_nsec = (long)(left % 1000000000);
    return 1;
}

int gpio_deadline_passed(const gpio_deadline *d)
{
    return !d->forever && now_ns() >= d->end_ns;
}
