/* server: the daemon side of the socket protocol (sim/SOCKET.md) — one request in, one response out, per connection.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_SERVER_H
#define FCSIM_SERVER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fcsim/sim.h"
#include "sockwire.h"

/** The controllers a daemon serves and who holds their interface claims. */
struct server {
    struct fcsim **sims;
    unsigned count;
    int *owner; /**< per controller: id of the connection holding the claim, -1 if none */
};

/** Per-connection protocol state. */
struct server_conn {
    int id;
    bool hello; /**< HELLO succeeded */
};

/** Handle request `h` with `payload` (h->len bytes) from connection `conn`; write the whole response into
 *  out[cap] (cap >= WIRE_HEADER + WIRE_MAX_PAYLOAD) and return its length. *close_after is set when the connection
 *  must be closed once the response is sent (failed HELLO). */
size_t server_handle(struct server *s, struct server_conn *conn, const struct sockwire_header *h,
                     const uint8_t *payload, uint8_t *out, size_t cap, bool *close_after);

/** A connection went away: release its claims. */
void server_conn_closed(struct server *s, const struct server_conn *conn);

#endif
