/* SPDX-License-Identifier: MIT */
/* The safety channel (filtercam/safety.h): PROTOCOL.md 1.2's vendor requests on EP0, over libusb without an
 * interface claim, over the simulator daemon without a claim, or straight to an in-process simulator. */
#include "filtercam/safety.h"

#include <errno.h>
#include <libusb.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "device/safety_internal.h"
#include "fcproto/usb.h"
#include "fcsim/client.h"
#include "transport/libusb/usb_internal.h"

#define CONTROL_TIMEOUT_MS 1000 /* one control transfer; the device answers within a main-loop pass */
#define SOCKET_TIMEOUT_MS  2000u

struct fc_safety {
    pthread_mutex_t mu;  /* one transfer at a time */
    libusb_context *ctx; /* usb */
    libusb_device_handle *h;
    struct fcsim_client *client; /* socket */
    unsigned idx;
    fc_safety_control_fn control; /* another backend (the in-process simulator, filtercam_sim) */
    void *backend;
    char serial[64];
    char describe[224];
};

static fc_result from_sim(int st)
{
    switch (st) {
    case FC_ERR_STALL:
        return FC_ERR_UNSUPPORTED;
    case FC_ERR_NO_DEVICE:
        return FC_ERR_DISCONNECTED;
    default:
        return st;
    }
}

static fc_result from_usb(int rc)
{
    return rc == LIBUSB_ERROR_PIPE ? FC_ERR_UNSUPPORTED : rc < 0 ? fc_usb_map_err(rc) : rc;
}

static fc_result alloc(fc_safety **out)
{
    fc_safety *s = calloc(1, sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    pthread_mutex_init(&s->mu, NULL);
    *out = s;
    return FC_OK;
}

static fc_result open_usb(fc_safety *s, const char *serial)
{
    int rc = libusb_init(&s->ctx);
    if (rc != LIBUSB_SUCCESS) {
        return fc_usb_map_err(rc);
    }
    fc_device_info info;
    rc = fc_usb_find_open_unclaimed(s->ctx, serial, &s->h, &info);
    if (rc != FC_OK) {
        return rc;
    }
    snprintf(s->serial, sizeof s->serial, "%s", info.serial);
    snprintf(s->describe, sizeof s->describe, "usb bus %03u device %03u serial %s (safety channel)", info.bus,
             info.address, info.serial);
    return FC_OK;
}

static fc_result open_socket(fc_safety *s, const char *path, const char *serial)
{
    int st = fcsim_client_connect(path, SOCKET_TIMEOUT_MS, &s->client);
    if (st != FC_OK) {
        return errno == EACCES ? FC_ERR_ACCESS : FC_ERR_NO_DEVICE;
    }
    for (unsigned i = 0; i < fcsim_client_count(s->client); i++) {
        char sn[64];
        struct fcsim_info info;
        if (fcsim_client_info(s->client, i, &info, sn, sizeof sn) < 0 || (serial && *serial && strcmp(sn, serial))) {
            continue;
        }
        s->idx = i;
        snprintf(s->serial, sizeof s->serial, "%s", sn);
        snprintf(s->describe, sizeof s->describe, "socket %.100s #%u serial %s (safety channel)", path, i, sn);
        return FC_OK;
    }
    return FC_ERR_NO_DEVICE;
}

fc_result fc_safety_open(const char *spec, const char *serial, fc_safety **out)
{
    if (!out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    const char *sock = spec && strncmp(spec, "socket:", 7) == 0 ? spec + 7 : NULL;
    if (!(spec == NULL || *spec == 0 || strcmp(spec, "usb") == 0 || (sock && *sock))) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_safety *s;
    int rc = alloc(&s);
    if (rc != FC_OK) {
        return rc;
    }
    rc = sock ? open_socket(s, sock, serial) : open_usb(s, serial);
    if (rc != FC_OK) {
        fc_safety_close(s);
        return rc;
    }
    *out = s;
    return FC_OK;
}

fc_result fc_safety_open_backend(fc_safety_control_fn control, void *ctx, const char *describe, fc_safety **out)
{
    if (!control || !out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result rc = alloc(out);
    if (rc != FC_OK) {
        return rc;
    }
    (*out)->control = control;
    (*out)->backend = ctx;
    snprintf((*out)->describe, sizeof(*out)->describe, "%s", describe);
    return FC_OK;
}

/* One vendor request to the device; returns the data-stage length or an error. */
static fc_result control(fc_safety *s, uint8_t rt, uint8_t req, uint16_t value, uint8_t *data, uint16_t len)
{
    pthread_mutex_lock(&s->mu);
    fc_result rc;
    if (s->h) {
        rc = from_usb(libusb_control_transfer(s->h, rt, req, value, 0, data, len, CONTROL_TIMEOUT_MS));
    } else if (s->client) {
        struct fcsim_setup setup = {rt, req, value, 0, len};
        uint8_t none[1];
        rc = from_sim(fcsim_client_control(s->client, s->idx, &setup, data ? data : none));
    } else {
        rc = from_sim(s->control(s->backend, rt, req, value, data, len));
    }
    pthread_mutex_unlock(&s->mu);
    return rc;
}

fc_result fc_safety_send(fc_safety *s, uint8_t request_id)
{
    if (!s || (request_id != FCP_MSG_STOP && request_id != FCP_MSG_ESTOP)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result rc = control(s, FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, request_id, NULL, 0);
    return rc < 0 ? rc : FC_OK;
}

fc_result fc_safety_status(fc_safety *s, fcp_status_rsp_msg_t *out)
{
    if (!s || !out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint8_t buf[64];
    fc_result n = control(s, FCP_USB_RT_VENDOR_IN, FCP_USB_REQ_STATUS, 0, buf, sizeof buf);
    if (n < 0) {
        return n;
    }
    fcp_msg_t m;
    if (fcp_msg_unpack(FCP_MSG_STATUS_RSP, buf, (size_t)n, &m, NULL) != FCP_ERR_OK) {
        return FC_ERR_PROTOCOL;
    }
    *out = m.u.status_rsp;
    return FC_OK;
}

const char *fc_safety_serial(const fc_safety *s)
{
    return s ? s->serial : "";
}

const char *fc_safety_describe(const fc_safety *s)
{
    return s ? s->describe : "";
}

void fc_safety_close(fc_safety *s)
{
    if (!s) {
        return;
    }
    if (s->h) {
        libusb_close(s->h);
    }
    if (s->ctx) {
        libusb_exit(s->ctx);
    }
    fcsim_client_close(s->client);
    pthread_mutex_destroy(&s->mu);
    free(s);
}
