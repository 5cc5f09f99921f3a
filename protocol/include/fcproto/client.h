/* Host-side reliability: sequence numbers, matching responses to requests, timeouts and retransmission.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_CLIENT_H
#define FCPROTO_CLIENT_H

#include "fcproto/messages.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Requests a host may have unanswered at once (the device caches FCP_REPLAY_DEPTH >= this many). */
#define FCP_MAX_OUTSTANDING 4u
/** Retransmissions after the first attempt before the request fails with TIMEOUT. Nine attempts: on a link that
 *  loses 11.5 % of attempts (5 % drop + 1 % corruption each way) a request then fails with probability ~3e-9. */
#define FCP_MAX_RETRIES     8u
/** Default transport margin added to each request's timeout_ms (USB); UART hosts add the frame time too. */
#define FCP_LINK_MARGIN_US  20000u

/** One outstanding request; frame holds the exact bytes for retransmission. */
typedef struct fcp_pending {
    uint8_t in_use;
    uint8_t id;
    uint8_t attempts; /**< transmissions so far */
    uint8_t held;     /**< its first transmission is still being written by its submitter (fcp_client_hold) */
    uint16_t seq;
    uint64_t deadline_us; /**< host monotonic time when the current attempt times out */
    uint32_t timeout_us;  /**< per-attempt timeout */
    uint16_t frame_len;
    uint8_t frame[FCP_MAX_FRAME];
} fcp_pending_t;

/** Client state (no allocation). Not thread-safe: one owner. */
typedef struct fcp_client {
    fcp_pending_t slot[FCP_MAX_OUTSTANDING];
    uint16_t next_seq;
    uint16_t next_event_seq; /**< expected seq of the next event */
    uint8_t have_event_seq;
    uint32_t link_margin_us;
    uint32_t retransmissions; /**< statistics */
    uint32_t events_lost;     /**< statistics: gaps seen in event sequence numbers */
} fcp_client_t;

/** Initialise; first_seq should be random per session (so a restarted host does not reuse recent numbers). */
void fcp_client_init(fcp_client_t *c, uint16_t first_seq, uint32_t link_margin_us);

/** Assign the next seq to request m, encode it into a free slot and return the frame to transmit.
 *  *slot = slot index. Errors: WRONG_DIRECTION (not a request), BUSY (FCP_MAX_OUTSTANDING in flight),
 *  and the errors of fcp_msg_encode (BAD_VALUE with diag). */
fcp_err_t fcp_client_submit(fcp_client_t *c, fcp_msg_t *m, uint64_t now_us, unsigned *slot, const uint8_t **frame,
                            size_t *frame_len, fcp_diag_t *diag);

/** Multi-threaded hosts whose submitter writes the frame itself, outside the lock that guards the client: mark the
 *  request as not yet on the link, so that fcp_client_poll neither retransmits nor times it out. A retransmission
 *  overtaking the first transmission could be answered and the window moved on before that late first copy
 *  arrives; once the device has forgotten the request it would execute it again (PROTOCOL.md §3). */
void fcp_client_hold(fcp_client_t *c, unsigned slot);

/** The held first transmission of request seq in slot left the host at now_us (or was lost): its timeout runs
 *  from now. Does nothing if that slot no longer holds that request. */
void fcp_client_sent(fcp_client_t *c, unsigned slot, uint16_t seq, uint64_t now_us);

/** Match a received response to its request by seq: returns OK and frees the slot (*slot = index), or AGAIN if
 *  no request with that seq is pending (a late duplicate after a retransmission: ignore it), or
 *  WRONG_DIRECTION if rsp is not a response. */
fcp_err_t fcp_client_match(fcp_client_t *c, const fcp_msg_t *rsp, unsigned *slot);

/** Check timeouts at time now_us. Returns OK with a frame to retransmit (send it, then call again), TIMEOUT
 *  for a request that exhausted FCP_MAX_RETRIES (its slot is freed; *slot and *seq say which), or AGAIN if
 *  nothing is due. */
fcp_err_t fcp_client_poll(fcp_client_t *c, uint64_t now_us, unsigned *slot, uint16_t *seq, const uint8_t **frame,
                          size_t *frame_len);

/** Account an event's seq; returns how many events were lost since the previous one (0 normally). After a
 *  gap the host should send GET_STATUS to resynchronise its view of the device. */
uint16_t fcp_client_event(fcp_client_t *c, uint16_t seq);

/** Earliest deadline of the outstanding requests (UINT64_MAX if none): how long a host may block in receive. */
uint64_t fcp_client_next_deadline(const fcp_client_t *c);

#ifdef __cplusplus
}
#endif
#endif
