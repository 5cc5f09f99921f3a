/* Frame encode/decode of one whole frame (see frame.h for the layout).
 * SPDX-License-Identifier: MIT */
#include "fcproto/frame.h"

#include <string.h>

#include "fcproto/crc.h"
#include "wire.h"

fcp_err_t fcp_frame_encode(uint8_t id, uint16_t seq, const uint8_t *payload, size_t len, uint8_t *out, size_t cap,
                           size_t *out_len)
{
    if (len > FCP_MAX_PAYLOAD) {
        return FCP_ERR_OVERSIZE;
    }
    if (cap < FCP_OVERHEAD + len) {
        return FCP_ERR_NO_SPACE;
    }
    out[0] = FCP_SYNC0;
    out[1] = FCP_SYNC1;
    out[2] = (uint8_t)len;
    out[3] = (uint8_t)(len ^ 0xFFu);
    out[4] = id;
    (void)fcp_wr_uint16_t(out, 5, seq);
    if (len > 0) {
        memmove(out + FCP_HEADER_SIZE, payload, len);
    }
    uint32_t crc = fcp_crc32(out + 2, FCP_HEADER_SIZE - 2 + len);
    (void)fcp_wr_uint32_t(out, FCP_HEADER_SIZE + len, crc);
    *out_len = FCP_OVERHEAD + len;
    return FCP_ERR_OK;
}

fcp_err_t fcp_frame_decode(const uint8_t *buf, size_t len, fcp_frame_t *frame, size_t *consumed)
{
    if (len >= 1 && buf[0] != FCP_SYNC0) {
        return FCP_ERR_GARBAGE;
    }
    if (len >= 2 && buf[1] != FCP_SYNC1) {
        return FCP_ERR_GARBAGE;
    }
    if (len < FCP_HEADER_SIZE) {
        return FCP_ERR_TRUNCATED;
    }
    uint8_t plen = buf[2];
    uint8_t check = (uint8_t)(0xFFu - plen);
    if (buf[3] != check) {
        return FCP_ERR_BAD_HEADER;
    }
    if (plen > FCP_MAX_PAYLOAD) {
        return FCP_ERR_OVERSIZE;
    }
    size_t total = FCP_OVERHEAD + plen;
    if (len < total) {
        return FCP_ERR_TRUNCATED;
    }
    uint32_t want;
    (void)fcp_rd_uint32_t(buf, FCP_HEADER_SIZE + plen, &want);
    if (fcp_crc32(buf + 2, FCP_HEADER_SIZE - 2 + plen) != want) {
        return FCP_ERR_BAD_CRC;
    }
    frame->id = buf[4];
    frame->len = plen;
    (void)fcp_rd_uint16_t(buf, 5, &frame->seq);
    frame->crc = want;
    frame->payload = buf + FCP_HEADER_SIZE;
    if (consumed) {
        *consumed = total;
    }
    return FCP_ERR_OK;
}
