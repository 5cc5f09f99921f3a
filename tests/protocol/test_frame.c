/* Frame layout against frames built by hand from PROTOCOL.md, and the verdict of every malformed class.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fcproto/crc.h"
#include "fcproto/messages.h"

/* Build a frame byte by byte as PROTOCOL.md describes it, with a bitwise CRC independent of the codec. */
static size_t hand_frame(uint8_t *out, uint8_t id, uint16_t seq, const uint8_t *payload, uint8_t len)
{
    size_t n = 0;
    out[n++] = 0xFC;
    out[n++] = 0x5A;
    out[n++] = len;
    out[n++] = (uint8_t)~len;
    out[n++] = id;
    out[n++] = (uint8_t)(seq & 0xFF);
    out[n++] = (uint8_t)(seq >> 8);
    for (uint8_t i = 0; i < len; i++) {
        out[n++] = payload[i];
    }
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 2; i < n; i++) {
        c ^= out[i];
        for (int b = 0; b < 8; b++) {
            c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
        }
    }
    c ^= 0xFFFFFFFFu;
    for (int b = 0; b < 4; b++) {
        out[n++] = (uint8_t)(c >> (8 * b));
    }
    return n;
}

static void test_hand_built(void)
{
    uint8_t want[FCP_MAX_FRAME], got[FCP_MAX_FRAME];
    size_t wn = hand_frame(want, 0x02, 0x0102, NULL, 0), gn = 0;
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_GET_STATUS, 0x0102);
    EXPECT_ERR(fcp_msg_encode(&m, got, sizeof got, &gn, NULL), FCP_ERR_OK);
    EXPECT_EQ(gn, wn);
    EXPECT(memcmp(got, want, wn) == 0);

    /* MOVE: every multi-byte field little-endian, in table order, no padding */
    const uint8_t payload[38] = {
        0x34, 0x12,             /* move_id 0x1234 */
        0x03, 0x01,             /* axis_mask, flags = TRIGGER */
        0x18, 0xFC, 0xFF, 0xFF, /* target_um[0] = -1000 */
        0x03, 0x02, 0x01, 0x00, /* target_um[1] = 0x00010203 */
        0x00, 0x00, 0x00, 0x00, /* target_um[2] = 0 */
        0x80, 0x84, 0x1E, 0x00, /* target_um[3] = 2000000 */
        0xA0, 0x86, 0x01, 0x00, /* max_velocity_um_s = 100000 */
        0x00, 0x00, 0x00, 0x00, /* max_accel_um_s2 = 0 (axis limit) */
        0xE8, 0x03, 0x00, 0x00, /* trigger_width_us = 1000 */
        0x03, 0x00,             /* trigger_count = 3 */
        0x20, 0xA1, 0x07, 0x00, /* trigger_interval_us = 500000 */
    };
    wn = hand_frame(want, 0x05, 0xFFFF, payload, sizeof payload);
    fcp_msg_init(&m, FCP_MSG_MOVE, 0xFFFF);
    m.u.move =
        (fcp_move_msg_t){0x1234, 3, FCP_MOVE_FLAG_TRIGGER, {-1000, 0x00010203, 0, 2000000}, 100000, 0, 1000, 3, 500000};
    EXPECT_ERR(fcp_msg_encode(&m, got, sizeof got, &gn, NULL), FCP_ERR_OK);
    EXPECT_EQ(gn, wn);
    EXPECT(memcmp(got, want, wn) == 0);

    fcp_msg_t back;
    size_t used = 0;
    EXPECT_ERR(fcp_msg_decode(want, wn, &back, &used, NULL), FCP_ERR_OK);
    EXPECT_EQ(used, wn);
    EXPECT_EQ(back.seq, 0xFFFF);
    EXPECT_EQ(back.u.move.target_um[0], -1000);
    EXPECT_EQ(back.u.move.trigger_interval_us, 500000);

    /* CLOCK response: a u64 */
    const uint8_t clk[8] = {0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x81};
    wn = hand_frame(want, 0x47, 7, clk, 8);
    EXPECT_ERR(fcp_msg_decode(want, wn, &back, NULL, NULL), FCP_ERR_OK);
    EXPECT(back.u.clock.time_us == 0x8102030405060708ull);
}

static void test_malformed(void)
{
    uint8_t f[FCP_MAX_FRAME + 8];
    const uint8_t ident[2] = {1, 0};
    size_t n = hand_frame(f, 0x01, 9, ident, 2);
    fcp_frame_t fr;
    fcp_msg_t m;
    fcp_diag_t d;
    EXPECT_ERR(fcp_frame_decode(f, n, &fr, NULL), FCP_ERR_OK);
    for (size_t k = 0; k < n; k++) {
        EXPECT_ERR(fcp_frame_decode(f, k, &fr, NULL), FCP_ERR_TRUNCATED);
    }

    uint8_t g[sizeof f];
    for (size_t i = 2; i < n; i++) { /* any flipped bit after the sync breaks the header check or the CRC */
        memcpy(g, f, n);
        g[i] ^= 0x10;
        fcp_err_t e = fcp_frame_decode(g, n, &fr, NULL);
        EXPECT(e == (i == 2 || i == 3 ? FCP_ERR_BAD_HEADER : FCP_ERR_BAD_CRC));
    }
    memcpy(g, f, n);
    g[0] = 0x00;
    EXPECT_ERR(fcp_frame_decode(g, n, &fr, NULL), FCP_ERR_GARBAGE);
    g[0] = 0xFC;
    g[1] = 0x00;
    EXPECT_ERR(fcp_frame_decode(g, n, &fr, NULL), FCP_ERR_GARBAGE);

    uint8_t big[FCP_MAX_PAYLOAD + 1] = {0};
    EXPECT_ERR(fcp_frame_encode(1, 0, big, sizeof big, g, sizeof g, &n), FCP_ERR_OVERSIZE);
    const uint8_t over[7] = {0xFC, 0x5A, 241, (uint8_t)~241u, 1, 0, 0};
    EXPECT_ERR(fcp_frame_decode(over, sizeof over, &fr, NULL), FCP_ERR_OVERSIZE);
    EXPECT_ERR(fcp_frame_encode(1, 0, ident, 2, g, 12, &n), FCP_ERR_NO_SPACE);

    n = hand_frame(g, 0x3E, 1, NULL, 0);
    EXPECT_ERR(fcp_msg_decode(g, n, &m, NULL, &d), FCP_ERR_UNKNOWN_ID);
    const uint8_t three[3] = {1, 0, 0};
    n = hand_frame(g, 0x01, 1, three, 3);
    EXPECT_ERR(fcp_msg_decode(g, n, &m, NULL, &d), FCP_ERR_BAD_LENGTH);
    EXPECT_EQ(d.detail, 2);
    const uint8_t magic[4] = {0x52, 0x4F, 0x42, 0x55}; /* not 'RBOT' */
    n = hand_frame(g, 0x11, 1, magic, 4);
    EXPECT_ERR(fcp_msg_decode(g, n, &m, NULL, &d), FCP_ERR_BAD_VALUE);
    EXPECT_EQ(d.field, 0);
    EXPECT_EQ(d.detail, (int32_t)FCP_REBOOT_MAGIC);
}

int main(void)
{
    test_hand_built();
    test_malformed();
    TEST_DONE();
}
