/* libFuzzer harness: arbitrary bytes through the stream decoder (random chunking), the whole-frame decoder, the
 * message unpacker and the device dispatcher; every delivered message must re-encode to its exact frame.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "fcproto/fcproto.h"

static void status(void *ctx, fcp_server_status_t *st)
{
    st->state = (uint8_t)(*(unsigned *)ctx % FCP_STATE_COUNT_);
    st->queue_depth = 1;
    st->queue_free = 3;
}

static fcp_err_t handle(void *ctx, const fcp_msg_t *req, fcp_msg_t *rsp, fcp_diag_t *diag)
{
    (void)diag;
    (*(unsigned *)ctx)++;
    if (rsp->id == FCP_MSG_MOVE_QUEUED) {
        rsp->u.move_queued.move_id = req->u.move.move_id;
    }
    return (*(unsigned *)ctx & 3u) == 0 ? FCP_ERR_QUEUE_FULL : FCP_ERR_OK; /* unfilled data responses: INTERNAL */
}

static void check_frame(const fcp_frame_t *f, fcp_server_t *srv)
{
    fcp_msg_t m;
    fcp_diag_t d;
    uint8_t again[FCP_MAX_FRAME], rsp[FCP_MAX_FRAME];
    size_t n = 0;
    if (fcp_msg_from_frame(f, &m, &d) == FCP_ERR_OK) {
        if (fcp_msg_encode(&m, again, sizeof again, &n, NULL) != FCP_ERR_OK) {
            abort();
        }
        if (n != FCP_OVERHEAD + f->len || memcmp(again + FCP_HEADER_SIZE, f->payload, f->len) != 0) {
            abort();
        }
    } else if (d.field != FCP_NONE_U8 && (fcp_msg_info(f->id) == NULL || d.field >= fcp_msg_info(f->id)->field_count)) {
        abort();
    }
    if (fcp_server_process(srv, f, rsp, sizeof rsp, &n) != FCP_ERR_NO_SPACE) {
        fcp_msg_t r;
        if (n == 0 || fcp_msg_decode(rsp, n, &r, NULL, NULL) != FCP_ERR_OK || r.seq != f->seq) {
            abort();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fcp_server_t srv;
    unsigned ctx = size;
    fcp_server_init(&srv, handle, status, &ctx);
    fcp_frame_t f;
    size_t used = 0;
    if (fcp_frame_decode(data, size, &f, &used) == FCP_ERR_OK) {
        if (used > size) {
            abort();
        }
        check_frame(&f, &srv);
    }
    fcp_stream_t s;
    fcp_stream_init(&s);
    size_t pos = 0, step = size ? 1u + data[0] % 97u : 1u; /* the first byte chooses the chunking */
    while (pos < size) {
        size_t end = pos + step < size ? pos + step : size;
        fcp_err_t e;
        do {
            e = fcp_stream_feed(&s, data + pos, end - pos, &used, &f);
            if (used > end - pos) {
                abort();
            }
            pos += used;
            if (e == FCP_ERR_OK) {
                check_frame(&f, &srv);
            }
        } while (e != FCP_ERR_AGAIN);
    }
    (void)fcp_stream_flush(&s);
    return 0;
}
