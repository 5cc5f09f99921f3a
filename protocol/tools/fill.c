/* Test support: valid random / extreme payloads for every message (see fill.h).
 * SPDX-License-Identifier: MIT */
#include "fill.h"

uint64_t fcp_fill_rand(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint64_t pick(const fcp_field_info_t *f, fcp_fill_mode_t mode, uint64_t *rng)
{
    uint64_t lo = (uint64_t)f->min, hi = f->max; /* two's complement: hi - lo is the span for signed too */
    if (mode == FCP_FILL_MIN) {
        return lo;
    }
    if (mode == FCP_FILL_MAX) {
        return hi;
    }
    uint64_t span = hi - lo, r = fcp_fill_rand(rng);
    if ((fcp_fill_rand(rng) & 7u) == 0) {
        return (r & 1u) ? hi : lo; /* ends of the range now and then */
    }
    return span == UINT64_MAX ? r : lo + r % (span + 1u);
}

bool fcp_fill_payload(const fcp_msg_info_t *mi, fcp_fill_mode_t mode, uint64_t *rng, uint8_t *payload, fcp_msg_t *m)
{
    for (unsigned i = 0; i < mi->field_count; i++) {
        for (unsigned k = 0; k < mi->fields[i].count; k++) {
            fcp_field_set(payload, mi, i, k, pick(&mi->fields[i], mode, rng));
        }
    }
    m->seq = 0;
    return fcp_msg_unpack(mi->id, payload, mi->payload_len, m, NULL) == FCP_ERR_OK;
}

bool fcp_fill_random_valid(const fcp_msg_info_t *mi, uint64_t *rng, uint8_t *payload, fcp_msg_t *m)
{
    for (int tries = 0; tries < 10000; tries++) {
        if (fcp_fill_payload(mi, FCP_FILL_RANDOM, rng, payload, m)) {
            return true;
        }
    }
    return false;
}
