/* link_faults: frame loss and corruption on the host link, per direction, from the board's seeded PRNG.
 * SPDX-License-Identifier: MIT
 *
 * With no fault configured for a direction, bytes pass through unchanged and at once. With a fault configured, the
 * byte stream is split into protocol frames (sync, len, ~len … CRC, see fcproto/frame.h); each complete frame is
 * dropped with p_drop, else has one random bit flipped with p_corrupt, then passed on. Bytes that cannot start a
 * frame pass through singly. So a fault hits whole frames however the sender chunks its writes. */
#ifndef FCSIM_LINK_FAULTS_H
#define FCSIM_LINK_FAULTS_H

#include <stddef.h>
#include <stdint.h>

#include "fcproto/frame.h"
#include "sim_prng.h"

/** Where passed-on bytes go. */
typedef void (*link_faults_sink)(void *arg, const uint8_t *data, size_t n);

/** One direction of the link. */
struct link_faults {
    double p_drop, p_corrupt;
    uint8_t buf[FCP_MAX_FRAME]; /**< frame being collected */
    size_t n;
    uint64_t frames, dropped, corrupted;
};

/** Pass `n` bytes through direction `d` (faults applied), delivering survivors to sink(arg, …). */
void link_faults_feed(struct link_faults *d, struct sim_prng *prng, const uint8_t *data, size_t n,
                      link_faults_sink sink, void *arg);

/** Forget a partly collected frame (link reset: unplug, power loss). */
void link_faults_reset(struct link_faults *d);

#endif
