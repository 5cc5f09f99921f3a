/* SPDX-License-Identifier: MIT */
/* Public transport calls: argument checks, then dispatch to the backend's ops table. */
#include <pthread.h>
#include <string.h>

#include "transport/transport_impl.h"

#define MAX_SPECS 4

static struct {
    pthread_mutex_t mu;
    size_t count;
    const char *spec[MAX_SPECS];
    fc_transport_spec_open open[MAX_SPECS];
} g_specs = {.mu = PTHREAD_MUTEX_INITIALIZER};

fc_result fc_transport_add_spec(const char *spec, fc_transport_spec_open open)
{
    fc_result rc = FC_OK;
    pthread_mutex_lock(&g_specs.mu);
    size_t i = 0;
    while (i < g_specs.count && strcmp(g_specs.spec[i], spec) != 0) {
        i++;
    }
    if (i < g_specs.count) {
        g_specs.open[i] = open;
    } else if (i == MAX_SPECS) {
        rc = FC_ERR_CAPACITY;
    } else {
        g_specs.spec[i] = spec;
        g_specs.open[i] = open;
        g_specs.count++;
    }
    pthread_mutex_unlock(&g_specs.mu);
    return rc;
}

static fc_transport_spec_open find_spec(const char *spec)
{
    fc_transport_spec_open open = NULL;
    pthread_mutex_lock(&g_specs.mu);
    for (size_t i = 0; i < g_specs.count && !open; i++) {
        if (strcmp(g_specs.spec[i], spec) == 0) {
            open = g_specs.open[i];
        }
    }
    pthread_mutex_unlock(&g_specs.mu);
    return open;
}

fc_result fc_transport_open_usb(const char *serial, fc_transport **out)
{
    if (!out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    return fc_transport_usb_open(serial, out);
}

fc_result fc_transport_open_socket(const char *path, fc_transport **out)
{
    if (!out || !path || !*path) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    return fc_transport_socket_open(path, NULL, out);
}

fc_result fc_transport_open_spec(const char *spec, const char *serial, fc_transport **out)
{
    if (!out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    if (!spec || !*spec || strcmp(spec, "usb") == 0) {
        return fc_transport_usb_open(serial, out);
    }
    if (strncmp(spec, "socket:", 7) == 0 && spec[7]) {
        return fc_transport_socket_open(spec + 7, serial, out);
    }
    if (strncmp(spec, "uart:", 5) == 0 && spec[5]) {
        return fc_transport_uart_open(spec + 5, out);
    }
    fc_transport_spec_open open = find_spec(spec);
    return open ? open(spec, out) : FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_transport_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    if (!t || (!data && len)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return t->ops->write(t, data, len, timeout_ms);
}

fc_result fc_transport_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    if (!t || !buf || !cap || !got) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *got = 0;
    return t->ops->read(t, buf, cap, got, timeout_ms);
}

fc_result fc_transport_control(fc_transport *t, uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                               uint8_t *data, uint16_t len, size_t *got, int timeout_ms)
{
    if (!t || !got || (!data && len)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *got = 0;
    if (!t->ops->control) {
        return FC_ERR_UNSUPPORTED;
    }
    return t->ops->control(t, request_type, request, value, index, data, len, got, timeout_ms);
}

fc_result fc_transport_reopen(fc_transport *t, int timeout_ms)
{
    if (!t) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return t->ops->reopen(t, timeout_ms);
}

void fc_transport_wake(fc_transport *t)
{
    if (t) {
        t->ops->wake(t);
    }
}

int fc_transport_connected(const fc_transport *t)
{
    return t ? t->ops->connected(t) : 0;
}

fc_transport_kind fc_transport_get_kind(const fc_transport *t)
{
    return t->kind;
}

const char *fc_transport_serial(const fc_transport *t)
{
    return t ? t->serial : "";
}

const char *fc_transport_describe(const fc_transport *t)
{
    return t ? t->describe : "";
}

void fc_transport_close(fc_transport *t)
{
    if (t) {
        t->ops->destroy(t);
    }
}
