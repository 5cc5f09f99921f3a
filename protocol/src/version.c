/* Protocol major/minor compatibility check and its user-facing message (no stdio: freestanding).
 * SPDX-License-Identifier: MIT */
#include "fcproto/version.h"

typedef struct sbuf {
    char *p;
    size_t cap, n;
} sbuf_t;

static void put(sbuf_t *b, const char *s)
{
    for (; *s; s++) {
        if (b->n + 1 < b->cap) {
            b->p[b->n++] = *s;
        }
    }
    if (b->cap > 0) {
        b->p[b->n] = '\0';
    }
}

static void put_u(sbuf_t *b, unsigned v)
{
    char tmp[4];
    size_t i = sizeof tmp - 1;
    tmp[i] = '\0';
    do {
        tmp[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v > 0 && i > 0);
    put(b, tmp + i);
}

static void put_ver(sbuf_t *b, unsigned major, unsigned minor)
{
    put_u(b, major);
    put(b, ".");
    put_u(b, minor);
}

fcp_err_t fcp_version_check(uint8_t dev_major, uint8_t dev_minor, char *msg, size_t cap)
{
    sbuf_t b = {msg, msg ? cap : 0, 0};
    if (b.cap > 0) {
        msg[0] = '\0';
    }
    if (dev_major == FCP_PROTO_MAJOR) {
        return FCP_ERR_OK;
    }
    put(&b, "the controller speaks protocol ");
    put_ver(&b, dev_major, dev_minor);
    put(&b, " but this host software speaks ");
    put_ver(&b, FCP_PROTO_MAJOR, FCP_PROTO_MINOR);
    put(&b, dev_major > FCP_PROTO_MAJOR ? ": update the host software (filtercam) to a release for protocol "
                                        : ": update the controller firmware to a release for protocol ");
    put_u(&b, FCP_PROTO_MAJOR > dev_major ? FCP_PROTO_MAJOR : dev_major);
    put(&b, ".x");
    return FCP_ERR_VERSION;
}
