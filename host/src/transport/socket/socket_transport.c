/* SPDX-License-Identifier: MIT */
/* The socket transport: the filtercam-sim daemon's USB-level traffic over its Unix socket (fcsim client). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/monotime.h"
#include "fcsim/client.h"
#include "transport/linkflags.h"
#include "transport/transport_impl.h"

enum {
    RPC_TIMEOUT_MS = 2000,
    POLL_MIN_US = 50,
    POLL_MAX_US = 2000,
    REOPEN_POLL_MS = 20,
    RUN_SLICE_US = 100000,
    GENERATION_CHECK_US = 20000
};

typedef struct sockt {
    fc_transport base;
    char path[108];
    char want_serial[64];
    struct fcsim_client *c; /* NULL while the daemon is unreachable; replaced only by the reader (reopen) */
    unsigned idx;           /* the daemon's controller we claimed */
    uint32_t generation;    /* usb_generation at claim: a change means the device re-enumerated */
    fc_linkflags fl;        /* its mutex also guards the pointer c; kick = a write (the device may answer now) */
} sockt;

static int map(int st)
{
    switch (st) {
    case FC_ERR_NO_DEVICE:
        return FC_ERR_DISCONNECTED;
    case FC_ERR_BUSY:
        return FC_ERR_BUSY;
    case FC_ERR_NO_MEMORY:
        return FC_ERR_NO_MEMORY;
    case FC_ERR_STALL:
        return FC_ERR_IO;
    case FC_ERR_IO:
    case FC_ERR_PROTOCOL:
        return FC_ERR_DISCONNECTED; /* the daemon went away: reopen reconnects */
    default:
        return FC_ERR_IO;
    }
}

static int mark_gone(sockt *s, int rc)
{
    if (rc == FC_ERR_DISCONNECTED) {
        fc_linkflags_set_connected(&s->fl, 0);
    }
    return rc;
}

/* Connect, find the controller (by serial, or the first attached one) and claim it. */
static int attach(sockt *s)
{
    struct fcsim_client *c = NULL;
    int st = fcsim_client_connect(s->path, RPC_TIMEOUT_MS, &c);
    if (st != FC_OK) {
        return errno == EACCES ? FC_ERR_ACCESS : FC_ERR_NO_DEVICE;
    }
    int rc = FC_ERR_NO_DEVICE;
    for (unsigned i = 0; i < fcsim_client_count(c); i++) {
        struct fcsim_info info;
        char serial[64];
        if (fcsim_client_info(c, i, &info, serial, sizeof serial) < 0) {
            continue;
        }
        if (s->want_serial[0] && strcmp(serial, s->want_serial) != 0) {
            continue;
        }
        if (!info.attached || info.bootloader) {
            /* With the daemon's fast clock virtual time moves only when a client runs it: let a scheduled
             * replug happen (a no-op with --realtime). */
            st = fcsim_client_run(c, i, RUN_SLICE_US);
            (void)st;
            continue;
        }
        st = fcsim_client_claim(c, i);
        if (st != FC_OK) {
            rc = map(st);
            continue;
        }
        s->idx = i;
        s->generation = info.usb_generation;
        snprintf(s->base.serial, sizeof s->base.serial, "%s", serial);
        snprintf(s->base.describe, sizeof s->base.describe, "socket %.100s #%u serial %s", s->path, i, serial);
        pthread_mutex_lock(&s->fl.mu);
        s->c = c;
        s->fl.connected = 1;
        pthread_mutex_unlock(&s->fl.mu);
        return FC_OK;
    }
    fcsim_client_close(c);
    return rc;
}

static void detach(sockt *s)
{
    pthread_mutex_lock(&s->fl.mu);
    struct fcsim_client *c = s->c;
    s->c = NULL;
    s->fl.connected = 0;
    pthread_mutex_unlock(&s->fl.mu);
    fcsim_client_close(c); /* closing the connection releases the claim */
}

static int still_attached(sockt *s)
{
    struct fcsim_info info;
    if (fcsim_client_info(s->c, s->idx, &info, NULL, 0) < 0) {
        return 0;
    }
    return info.attached && !info.bootloader && info.usb_generation == s->generation;
}

/* The client connection for a writer, NULL while disconnected. */
static struct fcsim_client *live_client(sockt *s)
{
    pthread_mutex_lock(&s->fl.mu);
    struct fcsim_client *c = s->fl.connected ? s->c : NULL;
    pthread_mutex_unlock(&s->fl.mu);
    return c;
}

static int sock_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    sockt *s = (sockt *)t;
    if (!s->c) {
        return FC_ERR_DISCONNECTED;
    }
    int64_t deadline = fc_deadline_us(timeout_ms);
    int64_t pause = POLL_MIN_US, next_check = fc_mono_us() + GENERATION_CHECK_US;
    for (;;) {
        int n = fcsim_client_bulk_in(s->c, s->idx, buf, cap, true);
        if (n > 0) {
            *got = (size_t)n;
            return FC_OK;
        }
        if (n < 0 && n != FC_ERR_AGAIN) {
            return mark_gone(s, map(n));
        }
        if (fc_linkflags_take_wake(&s->fl)) {
            return FC_ERR_INTERRUPTED;
        }
        if (n == 0) {
            continue;
        }
        if (fc_mono_us() >= next_check) { /* an unplug shows as NODEV; a re-enumeration (reset) only here */
            if (!still_attached(s)) {
                return mark_gone(s, FC_ERR_DISCONNECTED);
            }
            next_check = fc_mono_us() + GENERATION_CHECK_US;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_AGAIN;
        }
        /* The daemon answers each poll at once: poll again when a request went out, else back off while the
         * device stays quiet (it may still send events: moves, triggers). */
        if (fc_linkflags_nap(&s->fl, fc_mono_us() + pause)) {
            pause = POLL_MIN_US;
        } else {
            pause = pause * 2 > POLL_MAX_US ? POLL_MAX_US : pause * 2;
        }
    }
}

static int sock_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    sockt *s = (sockt *)t;
    struct fcsim_client *c = live_client(s);
    if (!c) {
        return FC_ERR_DISCONNECTED;
    }
    int64_t deadline = fc_deadline_us(timeout_ms);
    for (;;) {
        int n = fcsim_client_bulk_out(c, s->idx, data, len);
        if (n >= 0) {
            fc_linkflags_kick(&s->fl);
            return FC_OK;
        }
        if (n != FC_ERR_AGAIN) {
            return mark_gone(s, map(n));
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_TIMEOUT;
        }
        struct timespec ts = {0, POLL_MAX_US * 1000L}; /* endpoint NAKs until the firmware drained its buffer */
        nanosleep(&ts, NULL);
    }
}

static int sock_control(fc_transport *t, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint8_t *data,
                        uint16_t len, size_t *got, int timeout_ms)
{
    sockt *s = (sockt *)t;
    struct fcsim_client *c = live_client(s);
    if (!c) {
        return FC_ERR_DISCONNECTED;
    }
    struct fcsim_setup setup = {.bmRequestType = rt, .bRequest = req, .wValue = value, .wIndex = index, .wLength = len};
    uint8_t scratch[1];
    int n = fcsim_client_control(c, s->idx, &setup, data ? data : scratch);
    if (n < 0) {
        return mark_gone(s, map(n));
    }
    *got = (size_t)n;
    return FC_OK;
}

static int sock_reopen(fc_transport *t, int timeout_ms)
{
    sockt *s = (sockt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    snprintf(s->want_serial, sizeof s->want_serial, "%s", s->base.serial);
    detach(s);
    for (;;) {
        int rc = attach(s);
        if (rc == FC_OK || rc == FC_ERR_ACCESS) {
            return rc;
        }
        if (fc_linkflags_take_wake(&s->fl)) {
            return FC_ERR_INTERRUPTED;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_NO_DEVICE;
        }
        (void)fc_linkflags_nap(&s->fl, fc_mono_us() + REOPEN_POLL_MS * 1000);
    }
}

static void sock_wake(fc_transport *t)
{
    fc_linkflags_wake(&((sockt *)t)->fl);
}

static int sock_connected(const fc_transport *t)
{
    return fc_linkflags_connected(&((sockt *)t)->fl);
}

static void sock_destroy(fc_transport *t)
{
    sockt *s = (sockt *)t;
    detach(s);
    fc_linkflags_destroy(&s->fl);
    free(s);
}

static const fc_transport_ops sock_ops = {
    .write = sock_write,
    .read = sock_read,
    .control = sock_control,
    .reopen = sock_reopen,
    .wake = sock_wake,
    .connected = sock_connected,
    .destroy = sock_destroy,
};

fc_result fc_transport_socket_open(const char *path, const char *serial, fc_transport **out)
{
    if (strlen(path) >= sizeof((sockt *)0)->path) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    sockt *s = calloc(1, sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    if (fc_linkflags_init(&s->fl)) {
        free(s);
        return FC_ERR_NO_MEMORY;
    }
    s->base.ops = &sock_ops;
    s->base.kind = FC_TRANSPORT_SOCKET;
    snprintf(s->path, sizeof s->path, "%s", path);
    snprintf(s->want_serial, sizeof s->want_serial, "%s", serial ? serial : "");
    int rc = attach(s);
    if (rc != FC_OK) {
        sock_destroy(&s->base);
        return rc;
    }
    *out = &s->base;
    return FC_OK;
}
