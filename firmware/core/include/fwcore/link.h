/* link.h — host link: receive ring (filled by the link interrupt), frame decoding, request dispatch through the
 * codec's server (duplicate detection and replay), transmit ring of response and event frames.
 * SPDX-License-Identifier: MIT
 *
 * Sharing rules: rx[] and rx_head are written only by the producer (fw_core_link_rx, typically the USB interrupt);
 * rx_tail only by the main loop; each side reads the other's index (volatile, one aligned word) and the producer
 * writes the bytes before publishing rx_head behind a signal fence. rx_blocked and reset_req are set by the
 * producer (or any context) and cleared by the main loop. Everything else is main-loop only.
 *
 * Events are encoded (taking the next event seq) into a queue of LINK_EVENTS frames and moved to the transmit ring
 * whenever it has room for them plus one response, after every handled request and at the end of each poll, so
 * a response always precedes the events its request caused. When the host does not drain the IN pipe the queue
 * fills and the oldest event is dropped (PROTOCOL.md section 3: the host sees the gap in the event sequence).
 * A request is only decoded when the transmit ring has room for its response, so responses are never dropped.
 */
#ifndef FWCORE_LINK_H
#define FWCORE_LINK_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/frame.h"
#include "fcproto/messages.h"
#include "fcproto/server.h"
#include "fcproto/stream.h"

#define LINK_RX_SIZE         512u  /**< receive ring, bytes (power of two, >= 8 full-speed packets) */
#define LINK_TX_SIZE         2048u /**< transmit ring, bytes (power of two) */
#define LINK_FRAMES_PER_POLL 8u    /**< requests handled per fw_core_poll at most */
#define LINK_EVENTS          24u   /**< events queued while the transmit ring is full (protocol: >= 16) */
#define LINK_EVENT_MAX       40u   /**< longest event frame (MOVE_DONE: 28 + 11 bytes) */
#define LINK_RX_TIMEOUT_US                                                                                             \
    100000u /**< UART only: a partial frame with no new byte this long is discarded (PROTOCOL 2.3) */

/** Host link state. */
struct link {
    uint8_t rx[LINK_RX_SIZE];
    volatile uint32_t rx_head;
    volatile uint32_t rx_tail;
    volatile uint8_t rx_blocked;
    volatile uint8_t reset_req;
    uint8_t tx[LINK_TX_SIZE];
    uint32_t tx_head, tx_tail;
    fcp_stream_t stream;
    fcp_server_t server;
    uint8_t ev[LINK_EVENTS][LINK_EVENT_MAX]; /**< encoded event frames, oldest at ev_head */
    uint8_t ev_len[LINK_EVENTS];
    uint8_t ev_head, ev_count;
    uint32_t events_dropped; /**< statistics: oldest events dropped on overflow */
    uint32_t frames_bad;     /**< statistics: stream verdicts other than OK/AGAIN */
    uint64_t rx_last_us;     /**< device time the last received byte was decoded */
    bool rx_more;            /**< the decoder gave a verdict: it may hold more frames */
};

struct fw_core;

/** Reset rings, decoder and server; the server executes requests with `handler` and `status` (dispatch.h's, which
 *  fw_core_init passes in: the link calls nothing above it). */
void link_init(struct fw_core *c, fcp_handler_fn handler, fcp_status_fn status);
/** Decode and dispatch received frames, then hand queued bytes to hal link_tx. Returns true if a request decoded
 *  (even one refused): the host is alive, and the caller feeds the host watchdog (machine_host_alive). [MAIN] */
bool link_poll(struct fw_core *c);
/** Queue event `ev` (its seq is assigned from the event counter). [MAIN] */
void link_event(struct fw_core *c, fcp_msg_t *ev);
/** Bytes waiting in the transmit ring. */
uint32_t link_tx_pending(const struct link *l);
/** Bytes waiting in the receive ring. */
uint32_t link_rx_pending(const struct link *l);
/** The link discards a stale partial frame after LINK_RX_TIMEOUT_US (a UART port, HAL_FLAG_UART_LINK). */
bool link_rx_times_out(const struct fw_core *c);
/** Events waiting for room in the transmit ring. */
uint32_t link_events_pending(const struct link *l);

#endif /* FWCORE_LINK_H */
