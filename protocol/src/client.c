/* Host-side request tracking: sequence numbers, response matching, timeouts and retransmission.
 * SPDX-License-Identifier: MIT */
#include "fcproto/client.h"

#include <string.h>

void fcp_client_init(fcp_client_t *c, uint16_t first_seq, uint32_t link_margin_us)
{
    memset(c, 0, sizeof *c);
    c->next_seq = first_seq;
    c->link_margin_us = link_margin_us;
}

fcp_err_t fcp_client_submit(fcp_client_t *c, fcp_msg_t *m, uint64_t now_us, unsigned *slot, const uint8_t **frame,
                            size_t *frame_len, fcp_diag_t *diag)
{
    const fcp_msg_info_t *mi = fcp_msg_info(m->id);
    if (mi == NULL) {
        return FCP_ERR_UNKNOWN_ID;
    }
    if (mi->dir != FCP_DIR_REQUEST) {
        return FCP_ERR_WRONG_DIRECTION;
    }
    unsigned i = 0;
    while (i < FCP_MAX_OUTSTANDING && c->slot[i].in_use) {
        i++;
    }
    if (i == FCP_MAX_OUTSTANDING) {
        return FCP_ERR_BUSY;
    }
    fcp_pending_t *p = &c->slot[i];
    m->seq = c->next_seq;
    size_t len = 0;
    fcp_err_t e = fcp_msg_encode(m, p->frame, sizeof p->frame, &len, diag);
    if (e != FCP_ERR_OK) {
        return e;
    }
    c->next_seq++;
    p->in_use = 1;
    p->id = m->id;
    p->seq = m->seq;
    p->attempts = 1;
    p->held = 0;
    p->timeout_us = (uint32_t)mi->timeout_ms * 1000u + c->link_margin_us;
    p->deadline_us = now_us + p->timeout_us;
    p->frame_len = (uint16_t)len;
    *slot = i;
    *frame = p->frame;
    *frame_len = len;
    return FCP_ERR_OK;
}

void fcp_client_hold(fcp_client_t *c, unsigned slot)
{
    if (slot < FCP_MAX_OUTSTANDING && c->slot[slot].in_use) {
        c->slot[slot].held = 1;
    }
}

void fcp_client_sent(fcp_client_t *c, unsigned slot, uint16_t seq, uint64_t now_us)
{
    if (slot >= FCP_MAX_OUTSTANDING) {
        return;
    }
    fcp_pending_t *p = &c->slot[slot];
    if (!p->in_use || p->seq != seq || !p->held) {
        return;
    }
    p->held = 0;
    p->deadline_us = now_us + p->timeout_us;
}

/* The request id a response names (ACK and ERROR carry it; other responses are implied by their id). */
static bool answers(const fcp_msg_t *rsp, const fcp_pending_t *p)
{
    if (rsp->id == FCP_MSG_ACK) {
        return rsp->u.ack.request_id == p->id;
    }
    if (rsp->id == FCP_MSG_ERROR) {
        return rsp->u.error.request_id == p->id;
    }
    const fcp_msg_info_t *req = fcp_msg_info(p->id);
    return req != NULL && req->reply == rsp->id;
}

fcp_err_t fcp_client_match(fcp_client_t *c, const fcp_msg_t *rsp, unsigned *slot)
{
    const fcp_msg_info_t *mi = fcp_msg_info(rsp->id);
    if (mi == NULL) {
        return FCP_ERR_UNKNOWN_ID;
    }
    if (mi->dir != FCP_DIR_RESPONSE) {
        return FCP_ERR_WRONG_DIRECTION;
    }
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        fcp_pending_t *p = &c->slot[i];
        if (p->in_use && p->seq == rsp->seq && answers(rsp, p)) {
            p->in_use = 0;
            *slot = i;
            return FCP_ERR_OK;
        }
    }
    return FCP_ERR_AGAIN;
}

fcp_err_t fcp_client_poll(fcp_client_t *c, uint64_t now_us, unsigned *slot, uint16_t *seq, const uint8_t **frame,
                          size_t *frame_len)
{
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        fcp_pending_t *p = &c->slot[i];
        if (!p->in_use || p->held || now_us < p->deadline_us) {
            continue;
        }
        *slot = i;
        *seq = p->seq;
        if (p->attempts > FCP_MAX_RETRIES) {
            p->in_use = 0;
            return FCP_ERR_TIMEOUT;
        }
        p->attempts++;
        p->deadline_us = now_us + p->timeout_us;
        c->retransmissions++;
        *frame = p->frame;
        *frame_len = p->frame_len;
        return FCP_ERR_OK;
    }
    return FCP_ERR_AGAIN;
}

uint16_t fcp_client_event(fcp_client_t *c, uint16_t seq)
{
    uint16_t gap = 0;
    if (c->have_event_seq) {
        gap = (uint16_t)(seq - c->next_event_seq);
    }
    c->have_event_seq = 1;
    c->next_event_seq = (uint16_t)(seq + 1u);
    c->events_lost += gap;
    return gap;
}

uint64_t fcp_client_next_deadline(const fcp_client_t *c)
{
    uint64_t t = UINT64_MAX;
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        if (c->slot[i].in_use && !c->slot[i].held && c->slot[i].deadline_us < t) {
            t = c->slot[i].deadline_us;
        }
    }
    return t;
}
