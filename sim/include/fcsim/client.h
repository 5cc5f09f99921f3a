/* fcsim client: the one implementation of the filtercam-sim socket protocol (sim/SOCKET.md), for host transports,
 * tests and the umockdev bridge.
 * SPDX-License-Identifier: MIT
 *
 * Each call is one request/response round trip on a Unix stream socket; `idx` selects the daemon's controller
 * (0-based). The calls mirror the in-process API of fcsim/sim.h and return the same codes: >= 0 on success,
 * a negative fc_result code on failure (the daemon's verdict, or FC_ERR_IO / FC_ERR_PROTOCOL for a broken
 * connection or an unintelligible reply; errno is then set).
 *
 * Thread safety: a client handle holds one connection and a mutex serialising round trips, so it may be shared by
 * threads. Interface claims belong to the connection: a claim is released when the connection closes.
 */
#ifndef FCSIM_CLIENT_H
#define FCSIM_CLIENT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fcsim/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

struct fcsim_client;

/** The socket path used when none is given, by the daemon and by clients alike: $FILTERCAM_SIM_SOCKET if set and
 *  non-empty, else $XDG_RUNTIME_DIR/filtercam-sim.sock, else /tmp/filtercam-sim-<uid>.sock. Writes it into
 *  buf[cap]; returns FC_OK or FC_ERR_INVALID_ARGUMENT if it does not fit (or is too long for a Unix socket address). */
int fcsim_client_default_path(char *buf, size_t cap);

/** Connect to the daemon at `path` and check its protocol version. `timeout_ms` bounds every later round trip
 *  (0: 5000). Returns FC_OK, FC_ERR_IO (no daemon; errno from connect), or FC_ERR_PROTOCOL (not an
 *  fcsim daemon or an incompatible major version). */
int fcsim_client_connect(const char *path, uint32_t timeout_ms, struct fcsim_client **out);

/** Close the connection (releases its claims). NULL ok. */
void fcsim_client_close(struct fcsim_client *c);

/** Number of controllers the daemon serves (learned at connect). */
unsigned fcsim_client_count(const struct fcsim_client *c);

/** State of controller `idx` and its serial string (NUL-terminated into serial[cap]; serial may be NULL). */
int fcsim_client_info(struct fcsim_client *c, unsigned idx, struct fcsim_info *info, char *serial, size_t cap);

/** Claim interface 0 of controller `idx` for this connection (bulk transfers need it). FC_ERR_BUSY if another
 *  connection holds it. */
int fcsim_client_claim(struct fcsim_client *c, unsigned idx);

/** Release a claim held by this connection. */
int fcsim_client_release(struct fcsim_client *c, unsigned idx);

/** fcsim_bulk_out() on the daemon's controller (needs the claim). */
int fcsim_client_bulk_out(struct fcsim_client *c, unsigned idx, const uint8_t *data, size_t len);

/** fcsim_bulk_in() (or fcsim_bulk_in_run() when `run` is true) on the daemon's controller (needs the claim). */
int fcsim_client_bulk_in(struct fcsim_client *c, unsigned idx, uint8_t *buf, size_t cap, bool run);

/** fcsim_control(): `data` holds wLength bytes (in or out). */
int fcsim_client_control(struct fcsim_client *c, unsigned idx, const struct fcsim_setup *setup, uint8_t *data);

/** fcsim_descriptors(). */
int fcsim_client_descriptors(struct fcsim_client *c, unsigned idx, uint8_t *buf, size_t cap);

/** fcsim_run(). */
int fcsim_client_run(struct fcsim_client *c, unsigned idx, uint64_t max_us);

/** fcsim_advance(); `now_us` (may be NULL) gets the virtual time after it. */
int fcsim_client_advance(struct fcsim_client *c, unsigned idx, uint64_t us, uint64_t *now_us);

/** fcsim_run_until_idle(). */
int fcsim_client_run_until_idle(struct fcsim_client *c, unsigned idx, uint64_t max_us, uint64_t *ran_us);

/** fcsim_axis(). */
int fcsim_client_axis(struct fcsim_client *c, unsigned idx, unsigned axis, struct fcsim_axis_state *out);

/** fcsim_trigger_count() into `*count`. */
int fcsim_client_trigger_count(struct fcsim_client *c, unsigned idx, uint64_t *count);

/** fcsim_trigger_log() (at most 256 pulses per call). */
int fcsim_client_trigger_log(struct fcsim_client *c, unsigned idx, uint64_t first, struct fcsim_trigger_pulse *out,
                             size_t cap);

/** fcsim_io(). */
int fcsim_client_io(struct fcsim_client *c, unsigned idx, struct fcsim_io_state *out);

/** fcsim_set_input(). */
int fcsim_client_set_input(struct fcsim_client *c, unsigned idx, unsigned input, bool value);

/** fcsim_inject_spec(): e.g. "power-loss" to power-cycle, "unplug@5s,replug@6s". `err` may be NULL. */
int fcsim_client_inject_spec(struct fcsim_client *c, unsigned idx, const char *spec, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
