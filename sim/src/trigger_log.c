/* trigger_log: ring of pulses with absolute indices.
 * SPDX-License-Identifier: MIT */
#include "trigger_log.h"

#include <stdlib.h>
#include <string.h>

bool trigger_log_init(struct trigger_log *t)
{
    memset(t, 0, sizeof *t);
    t->ring = calloc(TRIGGER_LOG_KEEP, sizeof *t->ring);
    return t->ring != NULL;
}

void trigger_log_free(struct trigger_log *t)
{
    free(t->ring);
    t->ring = NULL;
}

void trigger_log_start(struct trigger_log *t, uint64_t now_us, uint64_t device_us, const double *mm, unsigned axes)
{
    if (t->high) {
        return;
    }
    struct fcsim_trigger_pulse *p = &t->ring[t->count % TRIGGER_LOG_KEEP];
    memset(p, 0, sizeof *p);
    p->start_us = now_us;
    p->device_start_us = device_us;
    for (unsigned i = 0; i < axes && i < FCSIM_MAX_AXES; i++) {
        p->start_mm[i] = mm[i];
    }
    t->count++;
    t->high = true;
}

void trigger_log_end(struct trigger_log *t, uint64_t now_us, const double *mm, unsigned axes)
{
    if (!t->high || t->count == 0) {
        return;
    }
    struct fcsim_trigger_pulse *p = &t->ring[(t->count - 1) % TRIGGER_LOG_KEEP];
    p->end_us = now_us;
    for (unsigned i = 0; i < axes && i < FCSIM_MAX_AXES; i++) {
        p->end_mm[i] = mm[i];
    }
    t->high = false;
}

int trigger_log_copy(const struct trigger_log *t, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap)
{
    uint64_t oldest = t->count > TRIGGER_LOG_KEEP ? t->count - TRIGGER_LOG_KEEP : 0;
    if (first < oldest || first > t->count) {
        return FC_ERR_RANGE;
    }
    size_t n = 0;
    for (uint64_t i = first; i < t->count && n < cap; i++) {
        out[n++] = t->ring[i % TRIGGER_LOG_KEEP];
    }
    return (int)n;
}
