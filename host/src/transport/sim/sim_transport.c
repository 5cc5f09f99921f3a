/* SPDX-License-Identifier: MIT */
/* The in-process simulator transport: drives an fcsim controller from the reader's poll loop. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "fcsim/sim.h"
#include "filtercam/transport_sim.h"
#include "transport/linkflags.h"
#include "transport/transport_impl.h"

enum { RUN_SLICE_US = 100000, REOPEN_POLL_MS = 5 };

typedef struct simt {
    fc_transport base;
    struct fcsim *sim;
    int owned, realtime;
    fc_linkflags fl;     /* connected / wake / kick (a write happened); fcsim has its own lock */
    uint32_t generation; /* usb_generation when (re)opened: a change means the device re-enumerated */
} simt;

/* Current attachment: 1 attached with our generation, 0 gone or re-enumerated. */
static int still_attached(simt *s)
{
    struct fcsim_info info;
    if (fcsim_info(s->sim, &info) != FC_OK) {
        return 0;
    }
    return info.attached && !info.bootloader && info.usb_generation == s->generation;
}

/* Sleep until a write, a wake, the monotonic `until_us`, or `deadline_us`, whichever is first. */
static void idle_wait(simt *s, int64_t until_us, int64_t deadline_us)
{
    (void)fc_linkflags_nap(&s->fl, until_us < deadline_us ? until_us : deadline_us);
}

static int mark_gone(simt *s)
{
    fc_linkflags_set_connected(&s->fl, 0);
    return FC_ERR_DISCONNECTED;
}

static int sim_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    simt *s = (simt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms), until = INT64_MAX;
    int idle = 0;
    for (;;) {
        if (!still_attached(s)) {
            return mark_gone(s);
        }
        int n = fcsim_bulk_in(s->sim, buf, cap);
        if (n > 0) {
            *got = (size_t)n;
            return FC_OK;
        }
        if (n == FC_ERR_NO_DEVICE) {
            return mark_gone(s);
        }
        if (n < 0 && n != FC_ERR_AGAIN) {
            return FC_ERR_IO; /* OVERFLOW: cap smaller than a packet */
        }
        if (fc_linkflags_take_wake(&s->fl)) {
            return FC_ERR_INTERRUPTED;
        }
        if (n == 0) {
            continue; /* a zero-length packet carries no bytes */
        }
        if (idle) {
            if (fc_mono_us() >= deadline) {
                return FC_ERR_AGAIN;
            }
            idle_wait(s, until, deadline); /* only new input (or, real time, the next event) changes anything */
        }
        uint64_t before = fcsim_now_us(s->sim);
        if (fcsim_run(s->sim, RUN_SLICE_US) != FC_OK) {
            return FC_ERR_IO;
        }
        if (s->realtime) {
            uint64_t ns;
            until = fcsim_next_deadline(s->sim, &ns) == FC_OK ? (int64_t)(ns / 1000) : INT64_MAX;
            idle = 1;
        } else {
            idle = fcsim_now_us(s->sim) == before; /* fast clock: time moves only while the machine is busy */
        }
    }
}

static int sim_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    simt *s = (simt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    for (;;) {
        if (!still_attached(s)) {
            return mark_gone(s);
        }
        int n = fcsim_bulk_out(s->sim, data, len);
        if (n >= 0) {
            break;
        }
        if (n == FC_ERR_NO_DEVICE) {
            return mark_gone(s);
        }
        if (n != FC_ERR_AGAIN) {
            return FC_ERR_IO;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_TIMEOUT;
        }
        if (fcsim_run(s->sim, RUN_SLICE_US) != FC_OK) { /* endpoint NAKs: let the firmware drain it */
            return FC_ERR_IO;
        }
    }
    fc_linkflags_kick(&s->fl);
    return FC_OK;
}

static int sim_control(fc_transport *t, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint8_t *data,
                       uint16_t len, size_t *got, int timeout_ms)
{
    simt *s = (simt *)t;
    if (!still_attached(s)) {
        return mark_gone(s);
    }
    struct fcsim_setup setup = {.bmRequestType = rt, .bRequest = req, .wValue = value, .wIndex = index, .wLength = len};
    uint8_t scratch[1];
    int n = fcsim_control(s->sim, &setup, data ? data : scratch);
    if (n == FC_ERR_NO_DEVICE) {
        return mark_gone(s);
    }
    if (n < 0) {
        return FC_ERR_IO;
    }
    *got = (size_t)n;
    return FC_OK;
}

/* Record the device's identity after an (re)attach. */
static void identify_sim(simt *s)
{
    struct fcsim_info info;
    if (fcsim_info(s->sim, &info) == FC_OK) {
        s->generation = info.usb_generation;
    }
    if (fcsim_serial(s->sim, s->base.serial, sizeof s->base.serial) < 0) {
        s->base.serial[0] = 0;
    }
    snprintf(s->base.describe, sizeof s->base.describe, "sim (in-process%s) serial %s",
             s->realtime ? ", real time" : "", s->base.serial);
}

static int sim_reopen(fc_transport *t, int timeout_ms)
{
    simt *s = (simt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    for (;;) {
        struct fcsim_info info;
        if (fcsim_info(s->sim, &info) != FC_OK) {
            return FC_ERR_IO;
        }
        if (info.attached && !info.bootloader) {
            identify_sim(s);
            while (fcsim_bulk_in(s->sim, (uint8_t[FCSIM_PACKET_SIZE]){0}, FCSIM_PACKET_SIZE) >= 0) {
            } /* discard what the old connection left queued */
            fc_linkflags_set_connected(&s->fl, 1);
            return FC_OK;
        }
        if (fc_linkflags_take_wake(&s->fl)) {
            return FC_ERR_INTERRUPTED;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_NO_DEVICE;
        }
        if (fcsim_run(s->sim, RUN_SLICE_US) != FC_OK) { /* a scheduled replug happens in virtual time */
            return FC_ERR_IO;
        }
        idle_wait(s, fc_mono_us() + REOPEN_POLL_MS * 1000, deadline);
    }
}

static void sim_wake(fc_transport *t)
{
    fc_linkflags_wake(&((simt *)t)->fl);
}

static int sim_connected(const fc_transport *t)
{
    simt *s = (simt *)t;
    return fc_linkflags_connected(&s->fl) && still_attached(s);
}

static void sim_destroy(fc_transport *t)
{
    simt *s = (simt *)t;
    if (s->owned) {
        fcsim_destroy(s->sim);
    }
    fc_linkflags_destroy(&s->fl);
    free(s);
}

static const fc_transport_ops sim_ops = {
    .write = sim_write,
    .read = sim_read,
    .control = sim_control,
    .reopen = sim_reopen,
    .wake = sim_wake,
    .connected = sim_connected,
    .destroy = sim_destroy,
};

/* Wrap `sim`; on failure destroys it if owned. */
static int wrap(struct fcsim *sim, int owned, fc_transport **out)
{
    simt *s = calloc(1, sizeof *s);
    if (!s || fc_linkflags_init(&s->fl)) {
        free(s);
        if (owned) {
            fcsim_destroy(sim);
        }
        return FC_ERR_NO_MEMORY;
    }
    s->base.ops = &sim_ops;
    s->base.kind = FC_TRANSPORT_SIM;
    s->sim = sim;
    s->owned = owned;
    struct fcsim_info info;
    s->realtime = fcsim_advance(sim, 0) == FC_ERR_STATE; /* advancing is refused only in real-time mode */
    if (fcsim_info(sim, &info) != FC_OK || !info.attached || info.bootloader) {
        sim_destroy(&s->base);
        return FC_ERR_NO_DEVICE;
    }
    fc_linkflags_set_connected(&s->fl, 1);
    identify_sim(s);
    *out = &s->base;
    return FC_OK;
}

fc_result fc_transport_open_sim(struct fcsim *sim, fc_transport **out)
{
    if (!sim || !out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    return wrap(sim, 0, out);
}

/* The specs "sim" and "sim:realtime": a new simulator owned by the transport. */
static fc_result open_owned(const char *spec, fc_transport **out)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    cfg.clock = strcmp(spec, "sim:realtime") == 0 ? FCSIM_CLOCK_REALTIME : FCSIM_CLOCK_FAST;
    struct fcsim *sim = NULL;
    int rc = fcsim_create(&cfg, &sim);
    if (rc != FC_OK) {
        return rc == FC_ERR_NO_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_IO;
    }
    return wrap(sim, 1, out);
}

struct fcsim *fc_transport_sim_handle(fc_transport *t)
{
    return t && t->kind == FC_TRANSPORT_SIM ? ((simt *)t)->sim : NULL;
}

fc_result fc_transport_sim_register(void)
{
    fc_result rc = fc_transport_add_spec("sim", open_owned);
    return rc != FC_OK ? rc : fc_transport_add_spec("sim:realtime", open_owned);
}
