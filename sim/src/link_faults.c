/* link_faults: split a byte stream into frames and drop or corrupt whole frames at random.
 * SPDX-License-Identifier: MIT */
#include "link_faults.h"

#include <string.h>

static void emit_frame(struct link_faults *d, struct sim_prng *prng, link_faults_sink sink, void *arg)
{
    d->frames++;
    if (sim_prng_chance(prng, d->p_drop)) {
        d->dropped++;
    } else {
        if (sim_prng_chance(prng, d->p_corrupt)) {
            d->corrupted++;
            uint64_t bit = sim_prng_below(prng, (uint64_t)d->n * 8u);
            d->buf[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        }
        sink(arg, d->buf, d->n);
    }
    d->n = 0;
}

/* buf[0] cannot start a frame: pass it on alone and keep the rest for rescanning. */
static void emit_garbage_byte(struct link_faults *d, link_faults_sink sink, void *arg)
{
    sink(arg, d->buf, 1);
    memmove(d->buf, d->buf + 1, d->n - 1);
    d->n--;
}

/* Decide about the collected bytes as far as they allow: a complete frame, a non-frame first byte, or wait. */
static void settle(struct link_faults *d, struct sim_prng *prng, link_faults_sink sink, void *arg)
{
    while (d->n > 0) {
        if (d->buf[0] != FCP_SYNC0 || (d->n >= 2 && d->buf[1] != FCP_SYNC1)) {
            emit_garbage_byte(d, sink, arg);
            continue;
        }
        if (d->n < 4) {
            return;
        }
        uint8_t len = d->buf[2];
        if ((unsigned)d->buf[3] + (unsigned)len != 0xFFu || len > FCP_MAX_PAYLOAD) { /* nlen = len ^ 0xFF */
            emit_garbage_byte(d, sink, arg);
            continue;
        }
        if (d->n < FCP_OVERHEAD + (size_t)len) {
            return;
        }
        emit_frame(d, prng, sink, arg);
        return;
    }
}

void link_faults_feed(struct link_faults *d, struct sim_prng *prng, const uint8_t *data, size_t n,
                      link_faults_sink sink, void *arg)
{
    if (!(d->p_drop > 0.0) && !(d->p_corrupt > 0.0) && d->n == 0) {
        if (n > 0) {
            sink(arg, data, n);
        }
        return;
    }
    for (size_t i = 0; i < n; i++) {
        d->buf[d->n++] = data[i];
        settle(d, prng, sink, arg);
    }
}

void link_faults_reset(struct link_faults *d)
{
    d->n = 0;
}
