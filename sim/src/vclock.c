/* vclock: virtual time and a handful of timer slots; the machine pops the earliest slot and runs its handler.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "vclock.h"

#include <time.h>

uint64_t vclock_wall_ns(void)
{
    struct timespec ts;
    /* CLOCK_MONOTONIC cannot fail on Linux with a valid pointer; a zero result would only freeze real-time pacing. */
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        return 0;
    }
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

void vclock_init(struct vclock *c, bool realtime)
{
    *c = (struct vclock){0};
    c->realtime = realtime;
    c->wall_epoch_ns = realtime ? vclock_wall_ns() : 0;
}

uint64_t vclock_wall_target(const struct vclock *c)
{
    if (!c->realtime) {
        return c->now_ns;
    }
    uint64_t wall = vclock_wall_ns();
    uint64_t v = wall > c->wall_epoch_ns ? wall - c->wall_epoch_ns : 0;
    return v > c->now_ns ? v : c->now_ns;
}

void vclock_arm(struct vclock *c, enum vclock_timer t, uint64_t at_ns)
{
    c->armed[t] = true;
    c->at_ns[t] = at_ns;
}

void vclock_disarm(struct vclock *c, enum vclock_timer t)
{
    c->armed[t] = false;
}

bool vclock_next_of(const struct vclock *c, unsigned mask, enum vclock_timer *t, uint64_t *at_ns)
{
    bool found = false;
    for (unsigned i = 0; i < VCLOCK_COUNT; i++) {
        if (!(mask & (1u << i)) || !c->armed[i]) {
            continue;
        }
        if (!found || c->at_ns[i] < *at_ns) {
            found = true;
            *t = (enum vclock_timer)i;
            *at_ns = c->at_ns[i];
        }
    }
    return found;
}

bool vclock_next(const struct vclock *c, enum vclock_timer *t, uint64_t *at_ns)
{
    return vclock_next_of(c, (1u << VCLOCK_COUNT) - 1u, t, at_ns);
}

void vclock_set(struct vclock *c, uint64_t at_ns)
{
    if (at_ns > c->now_ns) {
        c->now_ns = at_ns;
    }
}
