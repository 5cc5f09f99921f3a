/* Streaming decoder: resynchronisation rules, verdict sequences, and independence from how input is chunked.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fcproto/messages.h"
#include "fcproto/stream.h"

#define MAXV 2048

typedef struct verdicts {
    fcp_err_t v[MAXV];
    uint16_t seq[MAXV];
    size_t n;
} verdicts_t;

/* Feed data in chunks of the given sizes (cycled; 0 = all at once), collect verdicts, then flush. */
static void run(const uint8_t *data, size_t len, const size_t *chunks, size_t nchunks, verdicts_t *out)
{
    fcp_stream_t s;
    fcp_stream_init(&s);
    out->n = 0;
    size_t pos = 0, ci = 0;
    while (pos < len) {
        size_t c = nchunks ? chunks[ci++ % nchunks] : len;
        if (c > len - pos) {
            c = len - pos;
        }
        const uint8_t *p = data + pos;
        size_t left = c;
        fcp_err_t e;
        do {
            size_t used = 0;
            fcp_frame_t f;
            e = fcp_stream_feed(&s, p, left, &used, &f);
            EXPECT(used <= left);
            p += used;
            left -= used;
            if (e != FCP_ERR_AGAIN && out->n < MAXV) {
                out->seq[out->n] = e == FCP_ERR_OK ? f.seq : 0;
                out->v[out->n++] = e;
            }
        } while (e != FCP_ERR_AGAIN);
        EXPECT_EQ(left, 0);
        pos += c;
    }
    fcp_err_t e = fcp_stream_flush(&s);
    if (e != FCP_ERR_AGAIN && out->n < MAXV) {
        out->v[out->n++] = e;
    }
}

static size_t frame(uint8_t *out, uint16_t seq)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HEARTBEAT, seq);
    m.u.heartbeat.timeout_ms = (uint16_t)(seq % 60000u);
    size_t n = 0;
    EXPECT_ERR(fcp_msg_encode(&m, out, FCP_MAX_FRAME, &n, NULL), FCP_ERR_OK);
    return n;
}

static void expect_seq(const uint8_t *d, size_t n, const fcp_err_t *want, size_t nwant)
{
    static const size_t ones[1] = {1}, mixed[4] = {3, 1, 7, 2};
    verdicts_t a, b, c;
    run(d, n, NULL, 0, &a);
    run(d, n, ones, 1, &b);
    run(d, n, mixed, 4, &c);
    EXPECT_EQ(a.n, nwant);
    for (size_t i = 0; i < nwant && i < a.n; i++) {
        EXPECT_ERR(a.v[i], want[i]);
    }
    EXPECT_EQ(b.n, a.n);
    EXPECT_EQ(c.n, a.n);
    for (size_t i = 0; i < a.n && i < b.n && i < c.n; i++) {
        EXPECT_ERR(b.v[i], a.v[i]);
        EXPECT_ERR(c.v[i], a.v[i]);
    }
}

static void test_rules(void)
{
    uint8_t d[1024];
    size_t n;
    n = frame(d, 1);
    n += frame(d + n, 2);
    expect_seq(d, n, (const fcp_err_t[]){FCP_ERR_OK, FCP_ERR_OK}, 2);

    const uint8_t junk[5] = {0x00, 0xFC, 0x13, 0x5A, 0xFC};
    memcpy(d, junk, 5);
    n = 5 + frame(d + 5, 3);
    expect_seq(d, n, (const fcp_err_t[]){FCP_ERR_GARBAGE, FCP_ERR_OK}, 2);

    n = frame(d, 4) - 3; /* truncated frame, then a whole one: the bad candidate swallows part of it */
    n += frame(d + n, 5);
    expect_seq(d, n, (const fcp_err_t[]){FCP_ERR_BAD_CRC, FCP_ERR_OK}, 2);

    const uint8_t badhdr[4] = {0xFC, 0x5A, 0x02, 0x00};
    memcpy(d, badhdr, 4);
    n = 4 + frame(d + 4, 6);
    expect_seq(d, n, (const fcp_err_t[]){FCP_ERR_BAD_HEADER, FCP_ERR_OK}, 2);

    const uint8_t over[4] = {0xFC, 0x5A, 0xF5, 0x0A};
    memcpy(d, over, 4);
    n = 4 + frame(d + 4, 7);
    expect_seq(d, n, (const fcp_err_t[]){FCP_ERR_OVERSIZE, FCP_ERR_OK}, 2);

    n = frame(d, 8);
    expect_seq(d, n - 1, (const fcp_err_t[]){FCP_ERR_TRUNCATED}, 1);
    expect_seq(junk, 3, (const fcp_err_t[]){FCP_ERR_GARBAGE}, 1);
    expect_seq(d, 0, NULL, 0);
}

/* Random junk between frames: every frame is found, in order, whatever the chunking. */
static void test_random_mix(void)
{
    enum { FRAMES = 300 };
    static uint8_t d[FRAMES * (FCP_MAX_FRAME + 16)];
    size_t n = 0;
    unsigned x = 1;
    for (uint16_t k = 0; k < FRAMES; k++) {
        x = x * 1664525u + 1013904223u;
        unsigned junk = (x >> 24) % 12;
        for (unsigned j = 0; j < junk; j++) {
            x = x * 1664525u + 1013904223u;
            unsigned r = x >> 28;
            d[n++] = r < 3 ? 0xFC : r < 5 ? 0x5A : (uint8_t)(x >> 16);
        }
        if ((x >> 20) % 5 == 0) { /* a frame cut short */
            size_t f = frame(d + n, 60000);
            n += f / 2;
        }
        n += frame(d + n, k);
    }
    const size_t chunks[5] = {1, 64, 13, 250, 2};
    verdicts_t v;
    run(d, n, chunks, 5, &v);
    uint16_t next = 0;
    for (size_t i = 0; i < v.n; i++) {
        if (v.v[i] != FCP_ERR_OK) {
            continue;
        }
        EXPECT_EQ(v.seq[i], next);
        next++;
    }
    EXPECT_EQ(next, FRAMES);
}

int main(void)
{
    test_rules();
    test_random_mix();
    TEST_DONE();
}
