/* SPDX-License-Identifier: MIT */
/* CLOCK_MONOTONIC helpers shared by the transports and the controller client. */
#define _POSIX_C_SOURCE 200809L
#include "common/monotime.h"

#include <errno.h>
#include <time.h>

int64_t fc_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int64_t fc_mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int64_t fc_deadline_us(int timeout_ms)
{
    return timeout_ms < 0 ? INT64_MAX : fc_mono_us() + (int64_t)timeout_ms * 1000;
}

int fc_ms_left(int64_t deadline_us)
{
    if (deadline_us == INT64_MAX) {
        return -1;
    }
    int64_t left = deadline_us - fc_mono_us();
    return left <= 0 ? 0 : (int)((left + 999) / 1000);
}

int fc_cond_init_mono(pthread_cond_t *cv)
{
    pthread_condattr_t a;
    int rc = pthread_condattr_init(&a);
    if (rc) {
        return rc;
    }
    rc = pthread_condattr_setclock(&a, CLOCK_MONOTONIC);
    if (!rc) {
        rc = pthread_cond_init(cv, &a);
    }
    pthread_condattr_destroy(&a);
    return rc;
}

int fc_cond_wait_until(pthread_cond_t *cv, pthread_mutex_t *mu, int64_t deadline_us)
{
    if (deadline_us == INT64_MAX) {
        return pthread_cond_wait(cv, mu);
    }
    if (fc_mono_us() >= deadline_us) {
        return ETIMEDOUT;
    }
    struct timespec ts = {.tv_sec = (time_t)(deadline_us / 1000000), .tv_nsec = (long)(deadline_us % 1000000) * 1000};
    return pthread_cond_timedwait(cv, mu, &ts);
}
