/* link.c — receive ring, frame decoding and dispatch via fcp_server, transmit ring, event queue (drop oldest).
 * SPDX-License-Identifier: MIT */
#include "fwcore/link.h"

#include <stdatomic.h>
#include <string.h>

#include "fwcore/core.h"

void link_init(struct fw_core *c, fcp_handler_fn handler, fcp_status_fn status)
{
    struct link *l = &c->link;
    memset(l, 0, sizeof *l);
    fcp_stream_init(&l->stream);
    fcp_server_init(&l->server, handler, status, c);
}

uint32_t link_tx_pending(const struct link *l)
{
    return l->tx_head - l->tx_tail;
}

uint32_t link_rx_pending(const struct link *l)
{
    return l->rx_head - l->rx_tail;
}

bool link_rx_times_out(const struct fw_core *c)
{
    return (c->hal->flags & HAL_FLAG_UART_LINK) != 0;
}

static uint32_t tx_free(const struct link *l)
{
    return LINK_TX_SIZE - link_tx_pending(l);
}

/* Append a whole frame to the transmit ring; false (nothing written) if it does not fit. */
static bool tx_put(struct link *l, const uint8_t *data, size_t n)
{
    if (n > tx_free(l)) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        l->tx[(l->tx_head + i) % LINK_TX_SIZE] = data[i];
    }
    l->tx_head += (uint32_t)n;
    return true;
}

size_t fw_core_link_rx(struct fw_core *c, const uint8_t *data, size_t n)
{
    struct link *l = &c->link;
    uint32_t head = l->rx_head, space = LINK_RX_SIZE - (head - l->rx_tail);
    size_t take = n < space ? n : space;
    for (size_t i = 0; i < take; i++) {
        l->rx[(head + i) % LINK_RX_SIZE] = data[i];
    }
    atomic_signal_fence(memory_order_release);
    l->rx_head = head + (uint32_t)take;
    if (take < n) {
        l->rx_blocked = 1;
    }
    return take;
}

size_t fw_core_link_rx_space(const struct fw_core *c)
{
    return LINK_RX_SIZE - link_rx_pending(&c->link);
}

void fw_core_link_reset(struct fw_core *c)
{
    c->link.reset_req = 1;
}

uint32_t link_events_pending(const struct link *l)
{
    return l->ev_count;
}

void link_event(struct fw_core *c, fcp_msg_t *ev)
{
    struct link *l = &c->link;
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = 0;
    if (fcp_server_event(&l->server, ev, frame, sizeof frame, &len) != FCP_ERR_OK || len > LINK_EVENT_MAX) {
        l->events_dropped++; /* an event the table cannot encode: a firmware bug, counted */
        return;
    }
    if (l->ev_count == LINK_EVENTS) {
        l->ev_head = (uint8_t)((l->ev_head + 1u) % LINK_EVENTS); /* drop the oldest */
        l->ev_count--;
        l->events_dropped++;
    }
    unsigned slot = (l->ev_head + l->ev_count) % LINK_EVENTS;
    memcpy(l->ev[slot], frame, len);
    l->ev_len[slot] = (uint8_t)len;
    l->ev_count++;
}

/* Move queued events to the transmit ring while room for one response remains. */
static void flush_events(struct link *l)
{
    while (l->ev_count != 0 && tx_free(l) >= (uint32_t)l->ev_len[l->ev_head] + FCP_MAX_FRAME) {
        (void)tx_put(l, l->ev[l->ev_head], l->ev_len[l->ev_head]);
        l->ev_head = (uint8_t)((l->ev_head + 1u) % LINK_EVENTS);
        l->ev_count--;
    }
}

/* A request frame: server (replay or dispatch), response, then the events it raised. Returns whether the request
 * decoded (even one refused in this state): that shows the host is alive, which the caller of link_poll reports. */
static bool handle_frame(struct fw_core *c, const fcp_frame_t *f)
{
    struct link *l = &c->link;
    uint8_t out[FCP_MAX_FRAME];
    size_t out_len = 0;
    fcp_err_t verdict = fcp_server_process(&l->server, f, out, sizeof out, &out_len);
    if (out_len != 0) {
        (void)tx_put(l, out, out_len); /* room was checked before decoding */
    }
    flush_events(l);
    return verdict != FCP_ERR_UNKNOWN_ID && verdict != FCP_ERR_BAD_LENGTH && verdict != FCP_ERR_BAD_VALUE &&
           verdict != FCP_ERR_WRONG_DIRECTION;
}

/* Feed received bytes to the stream decoder while there is room for responses. After any verdict the decoder
 * is called again even without new bytes: a rejected candidate is rescanned from its second byte, so complete
 * frames may already wait in its buffer. */
static bool rx_poll(struct fw_core *c)
{
    struct link *l = &c->link;
    unsigned frames = 0;
    bool alive = false;
    while (frames < LINK_FRAMES_PER_POLL && tx_free(l) >= FCP_MAX_FRAME) {
        uint32_t head = l->rx_head;
        atomic_signal_fence(memory_order_acquire);
        uint32_t tail = l->rx_tail;
        if (head == tail && !l->rx_more) {
            break;
        }
        uint32_t start = tail % LINK_RX_SIZE, n = head - tail;
        if (n > LINK_RX_SIZE - start) {
            n = LINK_RX_SIZE - start; /* contiguous part */
        }
        size_t used = 0;
        fcp_frame_t f;
        if (n != 0) {
            l->rx_last_us = c->hal->clock_us(c->hal->ctx);
        }
        fcp_err_t e = fcp_stream_feed(&l->stream, &l->rx[start], n, &used, &f);
        atomic_signal_fence(memory_order_release);
        l->rx_tail = tail + (uint32_t)used;
        l->rx_more = e != FCP_ERR_AGAIN;
        if (e == FCP_ERR_OK) {
            alive |= handle_frame(c, &f);
            frames++;
        } else if (e != FCP_ERR_AGAIN) {
            l->frames_bad++; /* damaged frames are dropped silently; the host retransmits */
        }
    }
    return alive;
}

/* Offer the contiguous part of the transmit ring to the port. */
static void tx_poll(struct fw_core *c)
{
    struct link *l = &c->link;
    const struct hal_ops *h = c->hal;
    for (int pass = 0; pass < 2 && link_tx_pending(l) != 0; pass++) {
        uint32_t start = l->tx_tail % LINK_TX_SIZE, n = link_tx_pending(l);
        if (n > LINK_TX_SIZE - start) {
            n = LINK_TX_SIZE - start;
        }
        size_t sent = h->link_tx(h->ctx, &l->tx[start], n);
        l->tx_tail += (uint32_t)(sent > n ? n : sent);
        if (sent < n) {
            break;
        }
    }
}

bool link_poll(struct fw_core *c)
{
    struct link *l = &c->link;
    if (l->reset_req) {
        l->reset_req = 0;
        l->rx_tail = l->rx_head;
        l->tx_tail = l->tx_head;
        fcp_stream_init(&l->stream);
    }
    flush_events(l);
    bool alive = rx_poll(c);
    if (link_rx_times_out(c) && l->stream.n != 0 && link_rx_pending(l) == 0 &&
        c->hal->clock_us(c->hal->ctx) - l->rx_last_us >= LINK_RX_TIMEOUT_US) {
        (void)fcp_stream_flush(&l->stream); /* a stale partial frame: discard (TRUNCATED), resynchronise */
        l->frames_bad++;
    }
    if (l->rx_blocked && fw_core_link_rx_space(c) >= 64u) {
        l->rx_blocked = 0;
        if (c->hal->link_rx_resume != NULL) {
            c->hal->link_rx_resume(c->hal->ctx);
        }
    }
    flush_events(l);
    tx_poll(c);
    return alive;
}
