/* Streaming frame decoder: finds frames in an arbitrary byte stream and resynchronises after errors.
 * SPDX-License-Identifier: MIT
 *
 * Invariant: s->buf[0..n) is empty or starts with FCP_SYNC0 and is a prefix of a candidate frame. Bytes that
 * cannot start a frame are counted in s->garbage and reported as one GARBAGE verdict when the next sync pair
 * appears, except bytes within a candidate that was already reported as bad (s->protect). A rejected
 * candidate is rescanned from its second byte, so a frame that starts inside it is still found; a delivered frame
 * is removed from the front of the buffer only, so further frames inside the same rejected candidate follow. */
#include "fcproto/stream.h"

#include <string.h>

#include "fcproto/crc.h"
#include "wire.h"

void fcp_stream_init(fcp_stream_t *s)
{
    memset(s, 0, sizeof *s);
}

/* Discard k bytes from the front of the buffer, accounting them as garbage unless protected. */
static void drop_front(fcp_stream_t *s, size_t k)
{
    size_t prot = k < s->protect ? k : s->protect;
    s->protect -= prot;
    s->garbage += (uint32_t)(k - prot);
    s->bytes_skipped += (uint32_t)k;
    s->n -= k;
    if (s->n > 0) {
        memmove(s->buf, s->buf + k, s->n);
    }
}

/* Remove the frame returned by the previous call; the bytes behind it (the rest of a rejected candidate) stay. */
static void consume_frame(fcp_stream_t *s)
{
    size_t k = s->shift;
    s->protect = s->protect > k ? s->protect - k : 0;
    s->n -= k;
    if (s->n > 0) {
        memmove(s->buf, s->buf + k, s->n);
    }
    s->shift = 0;
}

/* Reject the current candidate: its bytes are covered by this verdict, rescan from its second byte. */
static fcp_err_t reject(fcp_stream_t *s, fcp_err_t verdict)
{
    s->protect = s->n;
    s->frames_bad++;
    drop_front(s, 1);
    return verdict;
}

/* Drop leading bytes until the buffer is empty or starts with a sync0. */
static void rescan(fcp_stream_t *s)
{
    size_t k = 0;
    while (k < s->n && s->buf[k] != FCP_SYNC0) {
        k++;
    }
    if (k > 0) {
        drop_front(s, k);
    }
}

/* Examine the buffer: OK (frame complete), AGAIN (*need = bytes wanted), or a verdict. */
static fcp_err_t examine(fcp_stream_t *s, fcp_frame_t *frame, size_t *need)
{
    for (;;) {
        rescan(s);
        if (s->n == 0) {
            *need = 1;
            return FCP_ERR_AGAIN;
        }
        if (s->n < 2) {
            *need = 2;
            return FCP_ERR_AGAIN;
        }
        if (s->buf[1] != FCP_SYNC1) {
            drop_front(s, 1); /* a lone sync0 is garbage */
            continue;
        }
        if (s->garbage > 0) {
            s->garbage = 0;
            return FCP_ERR_GARBAGE;
        }
        if (s->n < FCP_HEADER_SIZE) {
            *need = FCP_HEADER_SIZE;
            return FCP_ERR_AGAIN;
        }
        uint8_t plen = s->buf[2];
        uint8_t check = (uint8_t)(0xFFu - plen);
        if (s->buf[3] != check) {
            return reject(s, FCP_ERR_BAD_HEADER);
        }
        if (plen > FCP_MAX_PAYLOAD) {
            return reject(s, FCP_ERR_OVERSIZE);
        }
        size_t total = FCP_OVERHEAD + plen;
        if (s->n < total) {
            *need = total;
            return FCP_ERR_AGAIN;
        }
        uint32_t want;
        (void)fcp_rd_uint32_t(s->buf, FCP_HEADER_SIZE + plen, &want);
        if (fcp_crc32(s->buf + 2, FCP_HEADER_SIZE - 2 + plen) != want) {
            return reject(s, FCP_ERR_BAD_CRC);
        }
        frame->id = s->buf[4];
        frame->len = plen;
        (void)fcp_rd_uint16_t(s->buf, 5, &frame->seq);
        frame->crc = want;
        frame->payload = s->buf + FCP_HEADER_SIZE;
        s->shift = total;
        s->frames_ok++;
        return FCP_ERR_OK;
    }
}

fcp_err_t fcp_stream_feed(fcp_stream_t *s, const uint8_t *data, size_t len, size_t *used, fcp_frame_t *frame)
{
    size_t i = 0;
    if (s->shift > 0) { /* the frame returned by the previous call is consumed now */
        consume_frame(s);
    }
    for (;;) {
        size_t need = 0;
        fcp_err_t v = examine(s, frame, &need);
        if (v != FCP_ERR_AGAIN) {
            *used = i;
            return v;
        }
        if (s->n == 0) { /* fast path: skip input up to the next sync0 without copying */
            while (i < len && data[i] != FCP_SYNC0) {
                i++;
                s->garbage++;
                s->bytes_skipped++;
            }
        }
        if (i == len) {
            *used = i;
            return FCP_ERR_AGAIN;
        }
        size_t take = need - s->n;
        if (take > len - i) {
            take = len - i;
        }
        memcpy(s->buf + s->n, data + i, take);
        s->n += take;
        i += take;
    }
}

fcp_err_t fcp_stream_flush(fcp_stream_t *s)
{
    fcp_err_t v = FCP_ERR_AGAIN;
    if (s->shift > 0) {
        consume_frame(s);
    }
    if (s->n >= 2) {
        v = FCP_ERR_TRUNCATED; /* a sync pair and more: an incomplete frame */
        s->frames_bad++;
        s->bytes_skipped += (uint32_t)s->n;
    } else if (s->n == 1 || s->garbage > 0) {
        v = FCP_ERR_GARBAGE;
        s->bytes_skipped += (uint32_t)s->n;
    }
    uint32_t ok = s->frames_ok, bad = s->frames_bad, skipped = s->bytes_skipped;
    fcp_stream_init(s);
    s->frames_ok = ok;
    s->frames_bad = bad;
    s->bytes_skipped = skipped;
    return v;
}
