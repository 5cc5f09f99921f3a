/* SPDX-License-Identifier: MIT */
/* The libusb transport: asynchronous bulk transfers serviced by an event thread, unplug detection, reconnection. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "fcproto/usb.h"
#include "transport/libusb/usb_internal.h"
#include "transport/transport_impl.h"

enum { N_IN = 4, XFER_MAX = 1024, RX_SLOTS = 64, POLL_MS = 50 };

typedef struct rx_slot {
    size_t len;
    uint8_t data[XFER_MAX];
} rx_slot;

typedef struct usb_t {
    fc_transport base;
    libusb_context *ctx;
    libusb_device_handle *h; /* NULL while disconnected; changed only by the reader thread under mu */
    pthread_t ev_thread;
    int ev_started;
    atomic_int ev_stop;
    pthread_mutex_t mu;  /* guards everything below */
    pthread_cond_t cv;   /* any state change: rx data, completion, unplug, arrival, wake */
    pthread_mutex_t wmu; /* serialises writers */
    struct libusb_transfer *in[N_IN];
    uint8_t inbuf[N_IN][XFER_MAX];
    struct libusb_transfer *out;
    uint8_t *outbuf;
    size_t outcap;
    int out_done, out_status, out_actual;
    int in_flight; /* submitted transfers not yet completed */
    int connected, woken, arrived, overflow;
    rx_slot rx[RX_SLOTS];
    size_t rx_head, rx_count;
    libusb_hotplug_callback_handle hotplug;
    int has_hotplug;
} usb_t;

static int usb_destroy_err(usb_t *u, int rc);

/* IN completion (event thread): queue the data, resubmit while connected, flag an unplug. */
static void LIBUSB_CALL in_cb(struct libusb_transfer *x)
{
    usb_t *u = x->user_data;
    pthread_mutex_lock(&u->mu);
    u->in_flight--;
    if (x->status == LIBUSB_TRANSFER_COMPLETED || x->status == LIBUSB_TRANSFER_TIMED_OUT) {
        if (x->actual_length > 0) {
            if (u->rx_count == RX_SLOTS) {
                u->overflow++; /* reader too slow: the frame is dropped, the protocol retransmits */
            } else {
                rx_slot *s = &u->rx[(u->rx_head + u->rx_count++) % RX_SLOTS];
                s->len = (size_t)x->actual_length;
                memcpy(s->data, x->buffer, s->len);
            }
        }
        if (u->connected && libusb_submit_transfer(x) == LIBUSB_SUCCESS) {
            u->in_flight++;
        } else {
            u->connected = 0;
        }
    } else if (x->status != LIBUSB_TRANSFER_CANCELLED) {
        u->connected = 0; /* NO_DEVICE, ERROR, STALL, OVERFLOW: treat as gone, reopen recovers */
    }
    pthread_cond_broadcast(&u->cv);
    pthread_mutex_unlock(&u->mu);
}

/* OUT completion (event thread): hand the status to the waiting writer. */
static void LIBUSB_CALL out_cb(struct libusb_transfer *x)
{
    usb_t *u = x->user_data;
    pthread_mutex_lock(&u->mu);
    u->in_flight--;
    u->out_done = 1;
    u->out_status = x->status;
    u->out_actual = x->actual_length;
    if (x->status == LIBUSB_TRANSFER_NO_DEVICE) {
        u->connected = 0;
    }
    pthread_cond_broadcast(&u->cv);
    pthread_mutex_unlock(&u->mu);
}

/* Hotplug (event thread): an arrival wakes a waiting reopen; a departure of our device marks us disconnected. */
static int LIBUSB_CALL hotplug_cb(libusb_context *ctx, libusb_device *dev, libusb_hotplug_event ev, void *user)
{
    usb_t *u = user;
    pthread_mutex_lock(&u->mu);
    if (ev == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) {
        u->arrived = 1;
    } else if (u->h && libusb_get_device(u->h) == dev) {
        u->connected = 0;
    }
    pthread_cond_broadcast(&u->cv);
    pthread_mutex_unlock(&u->mu);
    return 0;
}

static void *event_thread(void *arg)
{
    usb_t *u = arg;
    while (!atomic_load(&u->ev_stop)) {
        struct timeval tv = {.tv_sec = 0, .tv_usec = 100000};
        int rc = libusb_handle_events_timeout_completed(u->ctx, &tv, NULL);
        (void)rc; /* LIBUSB_ERROR_INTERRUPTED on wake-up; any real error shows in the transfers' status */
    }
    return NULL;
}

/* Allocate the transfers of a new handle. A submitted transfer holds a reference to its device until it is freed,
 * so transfers live exactly as long as their handle: freed after any later context's libusb_exit, they would
 * release a device (and log through its context) whose context is gone. */
static int alloc_transfers(usb_t *u)
{
    for (int i = 0; i < N_IN; i++) {
        if (!(u->in[i] = libusb_alloc_transfer(0))) {
            return FC_ERR_NO_MEMORY;
        }
    }
    if (!(u->out = libusb_alloc_transfer(0))) {
        return FC_ERR_NO_MEMORY;
    }
    return FC_OK;
}

/* Free the transfers (none in flight); called before their handle is closed. */
static void free_transfers(usb_t *u)
{
    for (int i = 0; i < N_IN; i++) {
        libusb_free_transfer(u->in[i]);
        u->in[i] = NULL;
    }
    libusb_free_transfer(u->out);
    u->out = NULL;
}

/* Submit all IN transfers on the current handle; called with mu held. */
static int submit_ins(usb_t *u)
{
    for (int i = 0; i < N_IN; i++) {
        libusb_fill_bulk_transfer(u->in[i], u->h, FCP_USB_EP_IN, u->inbuf[i], XFER_MAX, in_cb, u, 0);
        int rc = libusb_submit_transfer(u->in[i]);
        if (rc != LIBUSB_SUCCESS) {
            return fc_usb_map_err(rc);
        }
        u->in_flight++;
    }
    return FC_OK;
}

/* Cancel every transfer, wait for their completions, free them, close the handle; called with mu held (reader
 * thread). */
static void drop_handle(usb_t *u)
{
    if (!u->h) {
        return;
    }
    u->connected = 0;
    for (int i = 0; i < N_IN && u->in[i]; i++) {
        int rc = libusb_cancel_transfer(u->in[i]);
        (void)rc; /* NOT_FOUND for transfers already completed */
    }
    while (u->in_flight > 0) {
        pthread_cond_wait(&u->cv, &u->mu);
    }
    free_transfers(u);
    libusb_device_handle *h = u->h;
    u->h = NULL;
    u->rx_count = 0;
    pthread_mutex_unlock(&u->mu);
    fc_usb_release_close(h);
    pthread_mutex_lock(&u->mu);
}

static void set_identity(usb_t *u, const fc_device_info *info)
{
    snprintf(u->base.serial, sizeof u->base.serial, "%s", info->serial);
    snprintf(u->base.describe, sizeof u->base.describe, "usb %03u:%03u serial %s", info->bus, info->address,
             info->serial[0] ? info->serial : "(none)");
}

/* Find and open the device (serial from base.serial or `serial`) and start reading; mu held. */
static int attach(usb_t *u, const char *serial)
{
    fc_device_info info;
    libusb_device_handle *h = NULL;
    pthread_mutex_unlock(&u->mu);
    int rc = fc_usb_find_open(u->ctx, serial, &h, &info);
    pthread_mutex_lock(&u->mu);
    if (rc != FC_OK) {
        return rc;
    }
    u->h = h;
    u->connected = 1;
    u->rx_count = 0;
    set_identity(u, &info);
    rc = alloc_transfers(u);
    if (rc == FC_OK) {
        rc = submit_ins(u);
    }
    if (rc != FC_OK) {
        drop_handle(u);
    }
    return rc;
}

/* Create the libusb context, register hotplug, start the event thread. Called with mu NOT held. */
static int ctx_start(usb_t *u)
{
    int rc = libusb_init(&u->ctx);
    if (rc != LIBUSB_SUCCESS) {
        u->ctx = NULL;
        return fc_usb_map_err(rc);
    }
    u->has_hotplug = 0;
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
        u->has_hotplug =
            libusb_hotplug_register_callback(
                u->ctx, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, 0, FCP_USB_VID,
                FCP_USB_PID, LIBUSB_HOTPLUG_MATCH_ANY, hotplug_cb, u, &u->hotplug) == LIBUSB_SUCCESS;
    }
    atomic_store(&u->ev_stop, 0);
    if (pthread_create(&u->ev_thread, NULL, event_thread, u)) {
        if (u->has_hotplug) {
            libusb_hotplug_deregister_callback(u->ctx, u->hotplug);
        }
        libusb_exit(u->ctx);
        u->ctx = NULL;
        return FC_ERR_NO_MEMORY;
    }
    u->ev_started = 1;
    return FC_OK;
}

/* Stop the event thread and destroy the context (no handle may be open). Called with mu NOT held. */
static void ctx_stop(usb_t *u)
{
    if (u->ev_started) {
        if (u->has_hotplug) {
            libusb_hotplug_deregister_callback(u->ctx, u->hotplug);
        }
        atomic_store(&u->ev_stop, 1);
        libusb_interrupt_event_handler(u->ctx);
        pthread_join(u->ev_thread, NULL);
        u->ev_started = 0;
    }
    if (u->ctx) {
        libusb_exit(u->ctx);
    }
    u->ctx = NULL;
}

static int usb_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    usb_t *u = (usb_t *)t;
    if (len > (size_t)INT32_MAX) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    pthread_mutex_lock(&u->wmu);
    pthread_mutex_lock(&u->mu);
    int rc = FC_OK;
    if (!u->connected || !u->h) {
        rc = FC_ERR_DISCONNECTED;
        goto out;
    }
    if (len > u->outcap) {
        uint8_t *nb = realloc(u->outbuf, len);
        if (!nb) {
            rc = FC_ERR_NO_MEMORY;
            goto out;
        }
        u->outbuf = nb;
        u->outcap = len;
    }
    if (len) {
        memcpy(u->outbuf, data, len);
    }
    libusb_fill_bulk_transfer(u->out, u->h, FCP_USB_EP_OUT, u->outbuf, (int)len, out_cb, u,
                              timeout_ms < 0 ? 0 : (unsigned)(timeout_ms ? timeout_ms : 1));
    u->out_done = 0;
    int e = libusb_submit_transfer(u->out);
    if (e != LIBUSB_SUCCESS) {
        rc = e == LIBUSB_ERROR_NO_DEVICE ? FC_ERR_DISCONNECTED : fc_usb_map_err(e);
        if (rc == FC_ERR_DISCONNECTED) {
            u->connected = 0;
        }
        goto out;
    }
    u->in_flight++;
    while (!u->out_done) { /* libusb's own timeout cancels the transfer, so completion always arrives */
        pthread_cond_wait(&u->cv, &u->mu);
    }
    switch (u->out_status) {
    case LIBUSB_TRANSFER_COMPLETED:
        rc = (size_t)u->out_actual == len ? FC_OK : FC_ERR_IO;
        break;
    case LIBUSB_TRANSFER_TIMED_OUT:
        rc = FC_ERR_TIMEOUT;
        break;
    case LIBUSB_TRANSFER_NO_DEVICE:
        rc = FC_ERR_DISCONNECTED;
        break;
    default:
        rc = FC_ERR_IO;
        break;
    }
out:
    pthread_mutex_unlock(&u->mu);
    pthread_mutex_unlock(&u->wmu);
    return rc;
}

static int usb_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    usb_t *u = (usb_t *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    int rc = FC_ERR_AGAIN;
    pthread_mutex_lock(&u->mu);
    for (;;) {
        if (u->rx_count) {
            rx_slot *s = &u->rx[u->rx_head];
            u->rx_head = (u->rx_head + 1) % RX_SLOTS;
            u->rx_count--;
            if (s->len > cap) {
                rc = FC_ERR_IO;
                break;
            }
            memcpy(buf, s->data, s->len);
            *got = s->len;
            rc = FC_OK;
            break;
        }
        if (u->woken) {
            u->woken = 0;
            rc = FC_ERR_INTERRUPTED;
            break;
        }
        if (!u->connected) {
            rc = FC_ERR_DISCONNECTED;
            break;
        }
        if (fc_cond_wait_until(&u->cv, &u->mu, deadline) == ETIMEDOUT) {
            break;
        }
    }
    pthread_mutex_unlock(&u->mu);
    return rc;
}

static int usb_control(fc_transport *t, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint8_t *data,
                       uint16_t len, size_t *got, int timeout_ms)
{
    usb_t *u = (usb_t *)t;
    pthread_mutex_lock(&u->mu);
    libusb_device_handle *h = u->connected ? u->h : NULL;
    pthread_mutex_unlock(&u->mu);
    if (!h) {
        return FC_ERR_DISCONNECTED;
    }
    /* The handle cannot be closed under us: only the reader thread (reopen/close) closes it. */
    int n = libusb_control_transfer(h, rt, req, value, index, data, len, timeout_ms < 0 ? 0 : (unsigned)timeout_ms);
    if (n < 0) {
        return fc_usb_map_err(n);
    }
    *got = (size_t)n;
    return FC_OK;
}

static int usb_reopen(fc_transport *t, int timeout_ms)
{
    usb_t *u = (usb_t *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    char serial[sizeof u->base.serial];
    memcpy(serial, u->base.serial, sizeof serial);
    pthread_mutex_lock(&u->mu);
    drop_handle(u);
    int rc;
    for (;;) {
        /* A fresh context rescans the bus: libusb's device list can miss a re-enumeration whose uevents it
         * did not see (no udev, containers, umockdev). */
        pthread_mutex_unlock(&u->mu);
        ctx_stop(u);
        rc = ctx_start(u);
        pthread_mutex_lock(&u->mu);
        u->arrived = 0;
        if (rc == FC_OK) {
            rc = attach(u, serial);
        }
        if (rc == FC_OK) {
            break;
        }
        if (u->woken) {
            u->woken = 0;
            rc = FC_ERR_INTERRUPTED;
            break;
        }
        if (fc_mono_us() >= deadline) {
            rc = rc == FC_ERR_ACCESS || rc == FC_ERR_BUSY ? rc : FC_ERR_NO_DEVICE;
            break;
        }
        /* Hotplug (where libusb has it) wakes us on arrival; the poll covers systems without it. */
        int64_t next = fc_mono_us() + (u->has_hotplug ? 4 : 1) * POLL_MS * 1000;
        while (!u->arrived && !u->woken && fc_mono_us() < next && fc_mono_us() < deadline) {
            fc_cond_wait_until(&u->cv, &u->mu, next < deadline ? next : deadline);
        }
    }
    pthread_mutex_unlock(&u->mu);
    return rc;
}

static void usb_wake(fc_transport *t)
{
    usb_t *u = (usb_t *)t;
    pthread_mutex_lock(&u->mu);
    u->woken = 1;
    pthread_cond_broadcast(&u->cv);
    pthread_mutex_unlock(&u->mu);
}

static int usb_connected(const fc_transport *t)
{
    usb_t *u = (usb_t *)t;
    pthread_mutex_lock(&u->mu);
    int c = u->connected;
    pthread_mutex_unlock(&u->mu);
    return c;
}

static void usb_destroy(fc_transport *t)
{
    usb_destroy_err((usb_t *)t, 0);
}

static const fc_transport_ops usb_ops = {
    .write = usb_write,
    .read = usb_read,
    .control = usb_control,
    .reopen = usb_reopen,
    .wake = usb_wake,
    .connected = usb_connected,
    .destroy = usb_destroy,
};

/* Tear down whatever part of u exists (also the error path of open); returns rc. */
static int usb_destroy_err(usb_t *u, int rc)
{
    if (u->ev_started) {
        pthread_mutex_lock(&u->mu);
        drop_handle(u);
        pthread_mutex_unlock(&u->mu);
    }
    ctx_stop(u);
    pthread_mutex_destroy(&u->wmu);
    pthread_cond_destroy(&u->cv);
    pthread_mutex_destroy(&u->mu);
    free(u->outbuf);
    free(u);
    return rc;
}

fc_result fc_transport_usb_open(const char *serial, fc_transport **out)
{
    usb_t *u = calloc(1, sizeof *u);
    if (!u) {
        return FC_ERR_NO_MEMORY;
    }
    u->base.ops = &usb_ops;
    u->base.kind = FC_TRANSPORT_USB;
    pthread_mutex_init(&u->mu, NULL);
    pthread_mutex_init(&u->wmu, NULL);
    if (fc_cond_init_mono(&u->cv)) {
        return usb_destroy_err(u, FC_ERR_NO_MEMORY);
    }
    int rc = ctx_start(u);
    if (rc != FC_OK) {
        return usb_destroy_err(u, rc);
    }
    pthread_mutex_lock(&u->mu);
    rc = attach(u, serial);
    pthread_mutex_unlock(&u->mu);
    if (rc != FC_OK) {
        return usb_destroy_err(u, rc == FC_ERR_DISCONNECTED ? FC_ERR_NO_DEVICE : rc);
    }
    *out = &u->base;
    return FC_OK;
}
