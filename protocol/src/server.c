/* Device-side request dispatch with duplicate suppression (see server.h).
 * SPDX-License-Identifier: MIT */
#include "fcproto/server.h"

#include <string.h>

void fcp_server_init(fcp_server_t *s, fcp_handler_fn handle, fcp_status_fn status, void *ctx)
{
    memset(s, 0, sizeof *s);
    fcp_replay_init(&s->replay);
    s->handle = handle;
    s->status = status;
    s->ctx = ctx;
}

static void error_response(fcp_msg_t *rsp, uint8_t req_id, fcp_err_t err, uint8_t state, const fcp_diag_t *d)
{
    uint16_t seq = rsp->seq;
    fcp_msg_init(rsp, FCP_MSG_ERROR, seq);
    rsp->u.error.request_id = req_id;
    rsp->u.error.error = (uint8_t)err;
    rsp->u.error.state = state;
    rsp->u.error.field = d->field;
    rsp->u.error.detail = d->detail;
}

/* Decode, check and execute; fills rsp (a success response or ERROR) and returns the verdict. */
static fcp_err_t execute(fcp_server_t *s, const fcp_frame_t *f, fcp_msg_t *rsp)
{
    fcp_msg_t req;
    fcp_diag_t d = {FCP_NONE_U8, 0};
    fcp_server_status_t st;
    s->status(s->ctx, &st);
    fcp_err_t e = fcp_msg_from_frame(f, &req, &d);
    const fcp_msg_info_t *mi = fcp_msg_info(f->id);
    if (e == FCP_ERR_OK && mi->dir != FCP_DIR_REQUEST) {
        e = FCP_ERR_WRONG_DIRECTION;
    }
    if (e == FCP_ERR_OK && !fcp_state_accepts((fcp_state_t)st.state, f->id)) {
        e = FCP_ERR_BAD_STATE;
        d.detail = st.state;
    }
    if (e == FCP_ERR_OK) {
        fcp_msg_init(rsp, mi->reply, f->seq);
        e = s->handle(s->ctx, &req, rsp, &d);
        s->executed++;
        s->status(s->ctx, &st);
    }
    rsp->seq = f->seq;
    if (e != FCP_ERR_OK) {
        error_response(rsp, f->id, e, st.state, &d);
        s->rejected++;
        return e;
    }
    if (rsp->id == FCP_MSG_ACK) {
        rsp->u.ack.request_id = f->id;
        rsp->u.ack.state = st.state;
        rsp->u.ack.queue_depth = st.queue_depth;
        rsp->u.ack.queue_free = st.queue_free;
    }
    return FCP_ERR_OK;
}

fcp_err_t fcp_server_process(fcp_server_t *s, const fcp_frame_t *f, uint8_t *out, size_t cap, size_t *out_len)
{
    const uint8_t *cached;
    size_t cached_len;
    *out_len = 0;
    if (f->id == FCP_MSG_IDENTIFY) {
        fcp_replay_init(&s->replay);
    }
    if (fcp_replay_lookup(&s->replay, f, &cached, &cached_len)) {
        if (cap < cached_len) {
            return FCP_ERR_NO_SPACE;
        }
        memcpy(out, cached, cached_len);
        *out_len = cached_len;
        s->replayed++;
        return FCP_ERR_OK;
    }
    fcp_msg_t rsp;
    fcp_msg_init(&rsp, FCP_MSG_ERROR, f->seq);
    fcp_err_t verdict = execute(s, f, &rsp);
    fcp_diag_t d;
    fcp_err_t e = fcp_msg_encode(&rsp, out, cap, out_len, &d);
    if (e == FCP_ERR_BAD_VALUE || e == FCP_ERR_UNKNOWN_ID) { /* the handler produced an invalid response */
        fcp_server_status_t st;
        s->status(s->ctx, &st);
        d.field = FCP_NONE_U8;
        d.detail = rsp.id;
        error_response(&rsp, f->id, FCP_ERR_INTERNAL, st.state, &d);
        verdict = FCP_ERR_INTERNAL;
        e = fcp_msg_encode(&rsp, out, cap, out_len, &d);
    }
    if (e != FCP_ERR_OK) {
        return e;
    }
    fcp_replay_store(&s->replay, f, out, *out_len);
    return verdict;
}

fcp_err_t fcp_server_event(fcp_server_t *s, fcp_msg_t *ev, uint8_t *out, size_t cap, size_t *out_len)
{
    const fcp_msg_info_t *mi = fcp_msg_info(ev->id);
    if (mi == NULL) {
        return FCP_ERR_UNKNOWN_ID;
    }
    if (mi->dir != FCP_DIR_EVENT) {
        return FCP_ERR_WRONG_DIRECTION;
    }
    ev->seq = s->event_seq;
    fcp_diag_t d;
    fcp_err_t e = fcp_msg_encode(ev, out, cap, out_len, &d);
    if (e == FCP_ERR_OK) {
        s->event_seq++;
    }
    return e;
}
