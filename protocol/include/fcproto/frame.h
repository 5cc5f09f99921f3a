/* Transport-independent framing of the filtercam protocol: one frame = sync, length, id, seq, payload, CRC-32.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_FRAME_H
#define FCPROTO_FRAME_H

#include "fcproto/codes.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Frame layout (all multi-byte fields little-endian):
 *   0  u8   sync0 = 0xFC
 *   1  u8   sync1 = 0x5A
 *   2  u8   len   = payload length, 0..FCP_MAX_PAYLOAD
 *   3  u8   nlen  = len ^ 0xFF (header check)
 *   4  u8   id    = message id
 *   5  u16  seq   = sequence number
 *   7  len  payload
 *   7+len u32 crc = CRC-32/ISO-HDLC over bytes 2 .. 6+len (len, nlen, id, seq, payload) */
#define FCP_SYNC0       0xFCu
#define FCP_SYNC1       0x5Au
#define FCP_HEADER_SIZE 7u
#define FCP_CRC_SIZE    4u
#define FCP_OVERHEAD    (FCP_HEADER_SIZE + FCP_CRC_SIZE)
#define FCP_MAX_PAYLOAD 240u
#define FCP_MAX_FRAME   (FCP_MAX_PAYLOAD + FCP_OVERHEAD) /* 251 */

/** A decoded frame; payload points into the decoded buffer (valid as long as that buffer). */
typedef struct fcp_frame {
    uint8_t id;
    uint8_t len;
    uint16_t seq;
    uint32_t crc;           /**< the frame's CRC (identifies retransmissions together with seq and id) */
    const uint8_t *payload; /**< len bytes */
} fcp_frame_t;

/** Build a frame around `len` payload bytes into out (cap bytes); *out_len = FCP_OVERHEAD + len.
 *  Errors: OVERSIZE (len > FCP_MAX_PAYLOAD), NO_SPACE (cap too small). No check of id or payload contents. */
fcp_err_t fcp_frame_encode(uint8_t id, uint16_t seq, const uint8_t *payload, size_t len, uint8_t *out, size_t cap,
                           size_t *out_len);

/** Decode exactly one frame starting at buf[0] (a whole datagram or a buffer); *consumed = frame size on success.
 *  Verdicts: OK; GARBAGE (buf[0..1] is not the sync); TRUNCATED (fewer bytes than the header or the declared
 *  length need); BAD_HEADER (nlen != len ^ 0xFF); OVERSIZE (len > FCP_MAX_PAYLOAD); BAD_CRC.
 *  The message id is not checked here (see fcp_msg_from_frame). consumed may be NULL. */
fcp_err_t fcp_frame_decode(const uint8_t *buf, size_t len, fcp_frame_t *frame, size_t *consumed);

#ifdef __cplusplus
}
#endif
#endif
