/* Duplicate detection on the device: a ring of the last responses keyed by the request's seq, id and CRC.
 * SPDX-License-Identifier: MIT */
#include "fcproto/replay.h"

#include <string.h>

void fcp_replay_init(fcp_replay_t *r)
{
    memset(r, 0, sizeof *r);
}

static bool same_request(const fcp_replay_entry_t *e, const fcp_frame_t *f)
{
    return e->valid && e->seq == f->seq && e->id == f->id && e->req_crc == f->crc;
}

bool fcp_replay_lookup(const fcp_replay_t *r, const fcp_frame_t *f, const uint8_t **rsp, size_t *rsp_len)
{
    for (unsigned i = 0; i < FCP_REPLAY_DEPTH; i++) {
        if (same_request(&r->e[i], f)) {
            *rsp = r->e[i].rsp;
            *rsp_len = r->e[i].rsp_len;
            return true;
        }
    }
    return false;
}

void fcp_replay_store(fcp_replay_t *r, const fcp_frame_t *f, const uint8_t *rsp, size_t rsp_len)
{
    if (rsp_len > FCP_MAX_FRAME) {
        return;
    }
    unsigned slot = r->next;
    for (unsigned i = 0; i < FCP_REPLAY_DEPTH; i++) {
        if (r->e[i].valid && r->e[i].seq == f->seq) { /* a new request reusing a seq replaces the old one */
            slot = i;
            break;
        }
    }
    fcp_replay_entry_t *e = &r->e[slot];
    e->valid = 1;
    e->id = f->id;
    e->seq = f->seq;
    e->req_crc = f->crc;
    e->rsp_len = (uint16_t)rsp_len;
    memcpy(e->rsp, rsp, rsp_len);
    if (slot == r->next) {
        r->next = (uint8_t)((r->next + 1u) % FCP_REPLAY_DEPTH);
    }
}
