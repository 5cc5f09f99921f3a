/* The shared vectors (protocol/vectors): every message decodes to its listed fields and re-encodes byte for
 * byte, every malformed frame gets its verdict, every stream its verdict sequence under any chunking.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fcproto/fcproto.h"

#define MAXTOK 64

typedef struct line {
    char kind[16];
    char *key[MAXTOK], *val[MAXTOK];
    int n;
} line_t;

static const char *get(const line_t *l, const char *key)
{
    for (int i = 0; i < l->n; i++) {
        if (strcmp(l->key[i], key) == 0) {
            return l->val[i];
        }
    }
    return NULL;
}

static int split(char *s, line_t *l)
{
    l->n = 0;
    char *tok = strtok(s, " \n");
    if (!tok || tok[0] == '#') {
        return 0;
    }
    snprintf(l->kind, sizeof l->kind, "%s", tok);
    while ((tok = strtok(NULL, " \n")) && l->n < MAXTOK) {
        char *eq = strchr(tok, '=');
        if (!eq) {
            return -1;
        }
        *eq = '\0';
        l->key[l->n] = tok;
        l->val[l->n++] = eq + 1;
    }
    return 1;
}

static size_t unhex(const char *h, uint8_t *out, size_t cap)
{
    size_t n = strlen(h) / 2;
    EXPECT(strlen(h) % 2 == 0 && n <= cap);
    for (size_t i = 0; i < n && i < cap; i++) {
        char b[3] = {h[2 * i], h[2 * i + 1], 0};
        out[i] = (uint8_t)strtoul(b, NULL, 16);
    }
    return n;
}

static fcp_err_t err_by_name(const char *name)
{
    for (int e = 0; e < FCP_ERR_COUNT_; e++) {
        if (strcmp(fcp_err_name((fcp_err_t)e), name) == 0) {
            return (fcp_err_t)e;
        }
    }
    fprintf(stderr, "unknown verdict %s\n", name);
    g_failures++;
    return FCP_ERR_COUNT_;
}

static unsigned g_per_id[256];

static void check_msg(const line_t *l)
{
    uint8_t frame[FCP_MAX_FRAME + 8], payload[FCP_MAX_PAYLOAD], again[FCP_MAX_FRAME];
    size_t n = unhex(get(l, "hex"), frame, sizeof frame), used = 0, an = 0;
    fcp_msg_t m;
    EXPECT_ERR(fcp_msg_decode(frame, n, &m, &used, NULL), FCP_ERR_OK);
    EXPECT_EQ(used, n);
    EXPECT_EQ(m.id, strtoul(get(l, "id"), NULL, 16));
    EXPECT_EQ(m.seq, strtoul(get(l, "seq"), NULL, 10));
    const fcp_msg_info_t *mi = fcp_msg_info(m.id);
    if (!mi) {
        return;
    }
    g_per_id[m.id]++;
    memset(payload, 0, sizeof payload);
    for (unsigned i = 0; i < mi->field_count; i++) { /* the listed values, through the generic accessor */
        const char *v = get(l, mi->fields[i].name);
        EXPECT(v != NULL);
        if (!v) {
            return;
        }
        char *end = (char *)v;
        for (unsigned k = 0; k < mi->fields[i].count; k++) {
            uint64_t x =
                fcp_type_signed(mi->fields[i].type) ? (uint64_t)strtoll(end, &end, 10) : strtoull(end, &end, 10);
            EXPECT(fcp_field_get(frame + FCP_HEADER_SIZE, mi, i, k) == x);
            fcp_field_set(payload, mi, i, k, x);
            if (*end == ',') {
                end++;
            }
        }
        EXPECT(*end == '\0');
    }
    fcp_msg_t from_values;
    from_values.seq = m.seq;
    EXPECT_ERR(fcp_msg_unpack(m.id, payload, mi->payload_len, &from_values, NULL), FCP_ERR_OK);
    EXPECT(memcmp(&from_values.u, &m.u, sizeof m.u) == 0);
    EXPECT_ERR(fcp_msg_encode(&from_values, again, sizeof again, &an, NULL), FCP_ERR_OK);
    EXPECT(an == n && memcmp(again, frame, n) == 0);
}

static unsigned g_classes[FCP_ERR_COUNT_ + 1];

static void check_bad(const line_t *l)
{
    uint8_t frame[2 * FCP_MAX_FRAME];
    size_t n = unhex(get(l, "hex"), frame, sizeof frame);
    fcp_msg_t m;
    fcp_diag_t d;
    fcp_err_t want = err_by_name(get(l, "verdict")), got = fcp_msg_decode(frame, n, &m, NULL, &d);
    EXPECT_ERR(got, want);
    g_classes[want]++;
    const char *field = get(l, "field"), *detail = get(l, "detail");
    if (field && got == FCP_ERR_BAD_VALUE) {
        EXPECT(strcmp(fcp_msg_info(frame[4])->fields[d.field].name, field) == 0);
    }
    if (detail) {
        EXPECT_EQ(d.detail, strtol(detail, NULL, 10));
    }
}

/* Verdicts of feeding the bytes in chunks of `chunk` (0 = all at once), as text like the vector file's. */
static void stream_verdicts(const uint8_t *b, size_t n, size_t chunk, char *out, size_t cap)
{
    fcp_stream_t s;
    fcp_stream_init(&s);
    size_t o = 0, pos = 0;
    out[0] = '\0';
    do {
        size_t end = chunk && pos + chunk < n ? pos + chunk : n;
        fcp_err_t e;
        do {
            size_t used = 0;
            fcp_frame_t f;
            e = fcp_stream_feed(&s, b + pos, end - pos, &used, &f);
            pos += used;
            if (e == FCP_ERR_AGAIN) {
                break;
            }
            o += (size_t)snprintf(out + o, cap - o, "%s%s", o ? "," : "", fcp_err_name(e));
            if (e == FCP_ERR_OK) {
                o += (size_t)snprintf(out + o, cap - o, ":0x%02X:%u", f.id, f.seq);
            }
        } while (o < cap);
    } while (pos < n);
    fcp_err_t e = fcp_stream_flush(&s);
    if (e != FCP_ERR_AGAIN) {
        o += (size_t)snprintf(out + o, cap - o, "%s%s", o ? "," : "", fcp_err_name(e));
    }
    if (o == 0) {
        snprintf(out, cap, "NONE");
    }
}

static void check_stream(const line_t *l)
{
    uint8_t b[4 * FCP_MAX_FRAME + 64];
    size_t n = unhex(get(l, "hex"), b, sizeof b);
    static const size_t chunks[] = {0, 1, 2, 5, 64};
    for (size_t c = 0; c < sizeof chunks / sizeof chunks[0]; c++) {
        char got[1024];
        stream_verdicts(b, n, chunks[c], got, sizeof got);
        if (strcmp(got, get(l, "verdicts")) != 0) {
            g_failures++;
            fprintf(stderr, "stream %s (chunk %zu): %s, expected %s\n", get(l, "name"), chunks[c], got,
                    get(l, "verdicts"));
        }
    }
}

static unsigned run_file(const char *dir, const char *name, void (*fn)(const line_t *), const char *kind)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    EXPECT(f != NULL);
    if (!f) {
        return 0;
    }
    static char buf[16384];
    unsigned count = 0;
    while (fgets(buf, sizeof buf, f)) {
        line_t l;
        int r = split(buf, &l);
        EXPECT(r >= 0);
        if (r <= 0) {
            continue;
        }
        EXPECT(strcmp(l.kind, kind) == 0 && get(&l, "hex") && get(&l, "name"));
        fn(&l);
        count++;
    }
    fclose(f);
    return count;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTOR_DIR\n", argv[0]);
        return 2;
    }
    EXPECT(run_file(argv[1], "messages.txt", check_msg, "msg") > 0);
    EXPECT(run_file(argv[1], "malformed.txt", check_bad, "bad") > 0);
    EXPECT(run_file(argv[1], "stream.txt", check_stream, "stream") > 0);
    for (size_t i = 0; i < fcp_msg_info_count(); i++) {
        EXPECT(g_per_id[fcp_msg_info_at(i)->id] >= 1);
    }
    static const fcp_err_t classes[] = {FCP_ERR_BAD_CRC,    FCP_ERR_TRUNCATED, FCP_ERR_OVERSIZE,   FCP_ERR_UNKNOWN_ID,
                                        FCP_ERR_BAD_LENGTH, FCP_ERR_GARBAGE,   FCP_ERR_BAD_HEADER, FCP_ERR_BAD_VALUE};
    for (size_t i = 0; i < sizeof classes / sizeof classes[0]; i++) {
        EXPECT(g_classes[classes[i]] >= 1);
    }
    TEST_DONE();
}
