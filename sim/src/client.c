/* client: the socket-protocol client (fcsim/client.h) — one blocking round trip per call, with a timeout.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "fcsim/client.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "sockwire.h"

struct fcsim_client {
    int fd;
    uint32_t timeout_ms;
    uint32_t tag;
    unsigned count;
    pthread_mutex_t lock;
    uint8_t buf[WIRE_HEADER + WIRE_MAX_PAYLOAD]; /* request, then response */
};

static uint64_t mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u;
}

/* Wait for fd to become ready for `events` before the deadline; 0 ok, -1 with errno (ETIMEDOUT on timeout). */
static int wait_fd(int fd, short events, uint64_t deadline)
{
    for (;;) {
        uint64_t now = mono_ms();
        if (now >= deadline) {
            errno = ETIMEDOUT;
            return -1;
        }
        struct pollfd p = {.fd = fd, .events = events};
        int r = poll(&p, 1, (int)(deadline - now));
        if (r > 0) {
            return 0;
        }
        if (r < 0 && errno != EINTR) {
            return -1;
        }
    }
}

static int send_all(struct fcsim_client *c, const uint8_t *p, size_t n, uint64_t deadline)
{
    while (n > 0) {
        ssize_t w = send(c->fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
            p += w;
            n -= (size_t)w;
        } else if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            return -1;
        } else if (wait_fd(c->fd, POLLOUT, deadline) != 0) {
            return -1;
        }
    }
    return 0;
}

static int recv_all(struct fcsim_client *c, uint8_t *p, size_t n, uint64_t deadline)
{
    while (n > 0) {
        ssize_t r = recv(c->fd, p, n, MSG_DONTWAIT);
        if (r > 0) {
            p += r;
            n -= (size_t)r;
        } else if (r == 0) {
            errno = ECONNRESET;
            return -1;
        } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            return -1;
        } else if (wait_fd(c->fd, POLLIN, deadline) != 0) {
            return -1;
        }
    }
    return 0;
}

/* One round trip: request payload req[req_len] (may alias c->buf + WIRE_HEADER); on return *rsp points at the
 * response payload after the status word and *rsp_len is its length. Returns the status, or IO / PROTO. */
static int round_trip(struct fcsim_client *c, uint16_t op, unsigned idx, const uint8_t *req, size_t req_len,
                      const uint8_t **rsp, size_t *rsp_len)
{
    if (req_len > WIRE_MAX_PAYLOAD || idx > 0xFFFFu) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint64_t deadline = mono_ms() + c->timeout_ms;
    struct sockwire_header h = {.len = (uint32_t)req_len, .op = op, .ctrl = (uint16_t)idx, .tag = ++c->tag};
    uint8_t hdr[WIRE_HEADER];
    sockwire_put_header(hdr, &h);
    if (send_all(c, hdr, sizeof hdr, deadline) != 0) {
        return FC_ERR_IO;
    }
    if (req_len && send_all(c, req, req_len, deadline) != 0) {
        return FC_ERR_IO;
    }
    struct sockwire_header rh;
    if (recv_all(c, c->buf, WIRE_HEADER, deadline) != 0) {
        return FC_ERR_IO;
    }
    sockwire_get_header(c->buf, &rh);
    if (rh.len < 4 || rh.len > WIRE_MAX_PAYLOAD || rh.op != (op | WIRE_RESPONSE) || rh.tag != h.tag) {
        errno = EPROTO;
        return FC_ERR_PROTOCOL;
    }
    if (recv_all(c, c->buf + WIRE_HEADER, rh.len, deadline) != 0) {
        return FC_ERR_IO;
    }
    struct sockwire_r r;
    sockwire_r_init(&r, c->buf + WIRE_HEADER, rh.len);
    int32_t status = (int32_t)sockwire_get_u32(&r);
    *rsp = c->buf + WIRE_HEADER + 4;
    *rsp_len = rh.len - 4;
    return status;
}

/* A request whose payload was written with a sockwire_w over req[]: lock, round trip, parse with `parse`. */
struct call {
    struct fcsim_client *c;
    uint8_t req[64];
    struct sockwire_w w;
    struct sockwire_r r; /* the response after the call */
    int status;
};

static void call_begin(struct call *k, struct fcsim_client *c)
{
    k->c = c;
    sockwire_w_init(&k->w, k->req, sizeof k->req);
}

static int call_do(struct call *k, uint16_t op, unsigned idx)
{
    const uint8_t *rsp = NULL;
    size_t len = 0;
    pthread_mutex_lock(&k->c->lock);
    k->status = round_trip(k->c, op, idx, k->req, k->w.n, &rsp, &len);
    sockwire_r_init(&k->r, rsp, rsp ? len : 0);
    return k->status;
}

static int call_end(struct call *k)
{
    int status = k->status;
    if (status >= 0 && !k->r.ok) {
        errno = EPROTO;
        status = FC_ERR_PROTOCOL;
    }
    pthread_mutex_unlock(&k->c->lock);
    return status;
}

int fcsim_client_default_path(char *buf, size_t cap)
{
    const char *env = getenv("FILTERCAM_SIM_SOCKET");
    const char *xdg = getenv("XDG_RUNTIME_DIR");
    int n;
    if (env && *env) {
        n = snprintf(buf, cap, "%s", env);
    } else if (xdg && *xdg) {
        n = snprintf(buf, cap, "%s/filtercam-sim.sock", xdg);
    } else {
        n = snprintf(buf, cap, "/tmp/filtercam-sim-%u.sock", (unsigned)getuid());
    }
    struct sockaddr_un addr;
    if (n < 0 || (size_t)n >= cap || (size_t)n >= sizeof addr.sun_path) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return FC_OK;
}

int fcsim_client_connect(const char *path, uint32_t timeout_ms, struct fcsim_client **out)
{
    *out = NULL;
    struct sockaddr_un addr = {.sun_family = AF_UNIX};
    if (!path || strlen(path) >= sizeof addr.sun_path) {
        errno = ENAMETOOLONG;
        return FC_ERR_INVALID_ARGUMENT;
    }
    strcpy(addr.sun_path, path);
    struct fcsim_client *c = calloc(1, sizeof *c);
    if (!c) {
        return FC_ERR_NO_MEMORY;
    }
    c->timeout_ms = timeout_ms ? timeout_ms : 5000u;
    pthread_mutex_init(&c->lock, NULL);
    c->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (c->fd < 0 || connect(c->fd, (struct sockaddr *)&addr, sizeof addr) != 0) {
        int saved = errno;
        fcsim_client_close(c);
        errno = saved;
        return FC_ERR_IO;
    }
    struct call k;
    call_begin(&k, c);
    sockwire_put_u32(&k.w, WIRE_MAGIC);
    sockwire_put_u16(&k.w, WIRE_MAJOR);
    sockwire_put_u16(&k.w, WIRE_MINOR);
    call_do(&k, WIRE_HELLO, 0);
    uint16_t major = sockwire_get_u16(&k.r);
    (void)sockwire_get_u16(&k.r);
    c->count = sockwire_get_u16(&k.r);
    int rc = call_end(&k);
    if (rc >= 0 && major != WIRE_MAJOR) {
        rc = FC_ERR_PROTOCOL;
    }
    if (rc < 0) {
        int saved = errno;
        fcsim_client_close(c);
        errno = saved;
        return rc == FC_ERR_IO ? rc : FC_ERR_PROTOCOL;
    }
    *out = c;
    return FC_OK;
}

void fcsim_client_close(struct fcsim_client *c)
{
    if (!c) {
        return;
    }
    if (c->fd >= 0) {
        close(c->fd);
    }
    pthread_mutex_destroy(&c->lock);
    free(c);
}

unsigned fcsim_client_count(const struct fcsim_client *c)
{
    return c->count;
}

int fcsim_client_info(struct fcsim_client *c, unsigned idx, struct fcsim_info *info, char *serial, size_t cap)
{
    struct call k;
    call_begin(&k, c);
    if (call_do(&k, WIRE_INFO, idx) >= 0) {
        struct fcsim_info tmp;
        sockwire_get_info(&k.r, info ? info : &tmp, serial, cap);
    }
    return call_end(&k);
}

static int simple(struct fcsim_client *c, uint16_t op, unsigned idx)
{
    struct call k;
    call_begin(&k, c);
    call_do(&k, op, idx);
    return call_end(&k);
}

int fcsim_client_claim(struct fcsim_client *c, unsigned idx)
{
    return simple(c, WIRE_CLAIM, idx);
}
int fcsim_client_release(struct fcsim_client *c, unsigned idx)
{
    return simple(c, WIRE_RELEASE, idx);
}

int fcsim_client_bulk_out(struct fcsim_client *c, unsigned idx, const uint8_t *data, size_t len)
{
    if (len > WIRE_MAX_BULK) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const uint8_t *rsp = NULL;
    size_t rlen = 0;
    pthread_mutex_lock(&c->lock);
    int rc = round_trip(c, WIRE_BULK_OUT, idx, data, len, &rsp, &rlen);
    pthread_mutex_unlock(&c->lock);
    return rc;
}

/* Copy a variable-length response payload (status = count) into buf[cap]. */
static int copy_out(struct call *k, uint8_t *buf, size_t cap)
{
    size_t n = sockwire_left(&k->r);
    if (k->status >= 0 && (n > cap || (size_t)k->status < n)) {
        k->r.ok = false;
    }
    const uint8_t *p = sockwire_get_bytes(&k->r, n);
    if (p && n) {
        memcpy(buf, p, n);
    }
    return call_end(k);
}

int fcsim_client_bulk_in(struct fcsim_client *c, unsigned idx, uint8_t *buf, size_t cap, bool run)
{
    if (cap > WIRE_MAX_BULK) {
        cap = WIRE_MAX_BULK;
    }
    struct call k;
    call_begin(&k, c);
    sockwire_put_u32(&k.w, (uint32_t)cap);
    sockwire_put_u8(&k.w, run ? 1u : 0u);
    call_do(&k, WIRE_BULK_IN, idx);
    if (k.status >= 0 && (size_t)k.status != sockwire_left(&k.r)) {
        k.r.ok = false;
    }
    return copy_out(&k, buf, cap);
}

int fcsim_client_control(struct fcsim_client *c, unsigned idx, const struct fcsim_setup *s, uint8_t *data)
{
    bool in = (s->bmRequestType & 0x80u) != 0;
    uint8_t req[8 + WIRE_MAX_CONTROL];
    if (s->wLength > WIRE_MAX_CONTROL) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    struct sockwire_w w;
    sockwire_w_init(&w, req, sizeof req);
    sockwire_put_u8(&w, s->bmRequestType);
    sockwire_put_u8(&w, s->bRequest);
    sockwire_put_u16(&w, s->wValue);
    sockwire_put_u16(&w, s->wIndex);
    sockwire_put_u16(&w, s->wLength);
    if (!in) {
        sockwire_put_bytes(&w, data, s->wLength);
    }
    const uint8_t *rsp = NULL;
    size_t rlen = 0;
    pthread_mutex_lock(&c->lock);
    int rc = round_trip(c, WIRE_CONTROL, idx, req, w.n, &rsp, &rlen);
    if (rc >= 0 && in && ((size_t)rc != rlen || rlen > s->wLength)) {
        rc = FC_ERR_PROTOCOL;
    } else if (rc >= 0 && in && rlen) {
        memcpy(data, rsp, rlen);
    }
    pthread_mutex_unlock(&c->lock);
    return rc;
}

int fcsim_client_descriptors(struct fcsim_client *c, unsigned idx, uint8_t *buf, size_t cap)
{
    struct call k;
    call_begin(&k, c);
    sockwire_put_u32(&k.w, (uint32_t)(cap > WIRE_MAX_BULK ? WIRE_MAX_BULK : cap));
    call_do(&k, WIRE_DESCRIPTORS, idx);
    return copy_out(&k, buf, cap);
}

static int u64_call(struct fcsim_client *c, uint16_t op, unsigned idx, uint64_t arg, uint64_t *out)
{
    struct call k;
    call_begin(&k, c);
    sockwire_put_u64(&k.w, arg);
    if (call_do(&k, op, idx) >= 0 && out) {
        *out = sockwire_get_u64(&k.r);
    }
    return call_end(&k);
}

int fcsim_client_run(struct fcsim_client *c, unsigned idx, uint64_t max_us)
{
    return u64_call(c, WIRE_RUN, idx, max_us, NULL);
}

int fcsim_client_advance(struct fcsim_client *c, unsigned idx, uint64_t us, uint64_t *now_us)
{
    return u64_call(c, WIRE_ADVANCE, idx, us, now_us);
}

int fcsim_client_run_until_idle(struct fcsim_client *c, unsigned idx, uint64_t max_us, uint64_t *ran_us)
{
    struct call k;
    call_begin(&k, c);
    sockwire_put_u64(&k.w, max_us);
    call_do(&k, WIRE_RUN_IDLE, idx);
    uint64_t ran = sockwire_get_u64(&k.r); /* present for OK and AGAIN */
    if (ran_us && (k.status == FC_OK || k.status == FC_ERR_AGAIN)) {
        *ran_us = ran;
    }
    if (k.status < 0) {
        k.r.ok = true;
    }
    return call_end(&k);
}

int fcsim_client_axis(struct fcsim_client *c, unsigned idx, unsigned axis, struct fcsim_axis_state *out)
{
    if (axis > 255) {
        return FC_ERR_RANGE;
    }
    struct call k;
    call_begin(&k, c);
    sockwire_put_u8(&k.w, (uint8_t)axis);
    if (call_do(&k, WIRE_AXIS, idx) >= 0) {
        sockwire_get_axis(&k.r, out);
    }
    return call_end(&k);
}

int fcsim_client_trigger_count(struct fcsim_client *c, unsigned idx, uint64_t *count)
{
    struct call k;
    call_begin(&k, c);
    if (call_do(&k, WIRE_TRIGGER_COUNT, idx) >= 0) {
        *count = sockwire_get_u64(&k.r);
    }
    return call_end(&k);
}

int fcsim_client_trigger_log(struct fcsim_client *c, unsigned idx, uint64_t first, struct fcsim_trigger_pulse *out,
                             size_t cap)
{
    if (cap > WIRE_MAX_PULSES) {
        cap = WIRE_MAX_PULSES;
    }
    struct call k;
    call_begin(&k, c);
    sockwire_put_u64(&k.w, first);
    sockwire_put_u32(&k.w, (uint32_t)cap);
    if (call_do(&k, WIRE_TRIGGER_LOG, idx) >= 0) {
        uint32_t n = sockwire_get_u32(&k.r);
        if (n > cap || (int)n != k.status) {
            k.r.ok = false;
        }
        for (uint32_t i = 0; k.r.ok && i < n; i++) {
            sockwire_get_pulse(&k.r, &out[i]);
        }
    }
    return call_end(&k);
}

int fcsim_client_io(struct fcsim_client *c, unsigned idx, struct fcsim_io_state *out)
{
    struct call k;
    call_begin(&k, c);
    if (call_do(&k, WIRE_IO, idx) >= 0) {
        sockwire_get_io(&k.r, out);
    }
    return call_end(&k);
}

int fcsim_client_set_input(struct fcsim_client *c, unsigned idx, unsigned input, bool value)
{
    if (input > 255) {
        return FC_ERR_RANGE;
    }
    struct call k;
    call_begin(&k, c);
    sockwire_put_u8(&k.w, (uint8_t)input);
    sockwire_put_u8(&k.w, value ? 1u : 0u);
    call_do(&k, WIRE_SET_INPUT, idx);
    return call_end(&k);
}

int fcsim_client_inject_spec(struct fcsim_client *c, unsigned idx, const char *spec, char *err, size_t errlen)
{
    size_t n = strlen(spec);
    const uint8_t *rsp = NULL;
    size_t rlen = 0;
    pthread_mutex_lock(&c->lock);
    int rc = round_trip(c, WIRE_FAULT, idx, (const uint8_t *)spec, n, &rsp, &rlen);
    if (err && errlen > 0) {
        size_t m = rc == FC_ERR_INVALID_ARGUMENT ? (rlen < errlen - 1 ? rlen : errlen - 1) : 0;
        if (m) {
            memcpy(err, rsp, m);
        }
        err[m] = '\0';
    }
    pthread_mutex_unlock(&c->lock);
    return rc;
}
