/* Streaming frame decoder with resynchronisation, for byte streams (USB bulk, UART, TCP socket).
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_STREAM_H
#define FCPROTO_STREAM_H

#include "fcproto/frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Decoder state; no allocation, sizeof ~ 270 bytes. Not thread-safe: one owner (feed from one context only). */
typedef struct fcp_stream {
    uint8_t buf[FCP_MAX_FRAME];
    size_t n;               /**< bytes held in buf (a candidate frame starting with sync0, or empty) */
    size_t shift;           /**< bytes of buf to drop before the next feed (the frame returned last) */
    size_t protect;         /**< leading bytes of buf that belong to a candidate already reported as bad */
    uint32_t garbage;       /**< garbage bytes skipped since the last verdict (reported as GARBAGE at the next sync) */
    uint32_t frames_ok;     /**< statistics: valid frames returned */
    uint32_t frames_bad;    /**< statistics: BAD_CRC / BAD_HEADER / OVERSIZE / TRUNCATED verdicts */
    uint32_t bytes_skipped; /**< statistics: bytes discarded outside valid frames */
} fcp_stream_t;

/** Reset the decoder (start of a session, or after a transport error). */
void fcp_stream_init(fcp_stream_t *s);

/** Feed up to len bytes (len may be 0); *used = bytes consumed. Returns:
 *   OK        a valid frame is in *frame (payload points into s, valid until the next call);
 *   AGAIN     all input consumed, no verdict yet;
 *   GARBAGE   bytes that cannot start a frame were skipped (reported when the next sync candidate appears);
 *   BAD_HEADER / OVERSIZE / BAD_CRC   a candidate frame was rejected; the decoder already resynchronised by
 *             rescanning from the byte after its sync0.
 *  Call again with the remaining input (possibly none) until it returns AGAIN: a rejected candidate may leave
 *  complete frames in the buffer. The verdict sequence does not depend on how the input is split into calls. */
fcp_err_t fcp_stream_feed(fcp_stream_t *s, const uint8_t *data, size_t len, size_t *used, fcp_frame_t *frame);

/** End of input (link closed or receive timeout): TRUNCATED if a partial frame was pending (it is discarded),
 *  GARBAGE if only unreported garbage was pending, AGAIN if nothing was pending. Resets the decoder. */
fcp_err_t fcp_stream_flush(fcp_stream_t *s);

#ifdef __cplusplus
}
#endif
#endif
