/* Test support: fill a message payload with valid random, minimum or maximum field values (vectors, tests, fuzz seeds).
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_TOOLS_FILL_H
#define FCPROTO_TOOLS_FILL_H

#include "fcproto/messages.h"

typedef enum fcp_fill_mode { FCP_FILL_RANDOM, FCP_FILL_MIN, FCP_FILL_MAX } fcp_fill_mode_t;

/** Deterministic 64-bit generator (splitmix64). */
uint64_t fcp_fill_rand(uint64_t *state);

/** Fill payload (mi->payload_len bytes) field by field: RANDOM draws each element uniformly from its range,
 *  MIN / MAX take the range ends. Then unpack into *m (id set, seq 0). Returns true if the result passes
 *  fcp_msg_unpack (cross-field rules can reject a fill; RANDOM callers simply retry). */
bool fcp_fill_payload(const fcp_msg_info_t *mi, fcp_fill_mode_t mode, uint64_t *rng, uint8_t *payload, fcp_msg_t *m);

/** fcp_fill_payload(RANDOM) retried up to 10000 times; false if no valid fill was found. */
bool fcp_fill_random_valid(const fcp_msg_info_t *mi, uint64_t *rng, uint8_t *payload, fcp_msg_t *m);

#endif
