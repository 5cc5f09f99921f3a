/* SPDX-License-Identifier: MIT */
/* Public transport calls: argument checks, then dispatch to the backend's ops table. */
#include <string.h>

#include "transport/transport_impl.h"

int fc_transport_open_usb(const char *serial, fc_transport **out)
{
    if (!out)
        return FC_DEV_E_INVALID;
    *out = NULL;
    return fc_transport_usb_open(serial, out);
}

int fc_transport_open_socket(const char *path, fc_transport **out)
{
    if (!out || !path || !*path)
        return FC_DEV_E_INVALID;
    *out = NULL;
    return fc_transport_socket_open(path, NULL, out);
}

int fc_transport_open_spec(const char *spec, const char *serial, fc_transport **out)
{
    if (!out)
        return FC_DEV_E_INVALID;
    *out = NULL;
    if (!spec || !*spec || strcmp(spec, "usb") == 0)
        return fc_transport_usb_open(serial, out);
    if (strncmp(spec, "socket:", 7) == 0 && spec[7])
        return fc_transport_socket_open(spec + 7, serial, out);
    if (strncmp(spec, "uart:", 5) == 0 && spec[5])
        return fc_transport_uart_open(spec + 5, out);
    if (strcmp(spec, "sim") == 0)
        return fc_transport_sim_open_owned(0, out);
    if (strcmp(spec, "sim:realtime") == 0)
        return fc_transport_sim_open_owned(1, out);
    return FC_DEV_E_INVALID;
}

int fc_transport_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    if (!t || (!data && len))
        return FC_DEV_E_INVALID;
    return t->ops->write(t, data, len, timeout_ms);
}

int fc_transport_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    if (!t || !buf || !cap || !got)
        return FC_DEV_E_INVALID;
    *got = 0;
    return t->ops->read(t, buf, cap, got, timeout_ms);
}

int fc_transport_control(fc_transport *t, uint8_t request_type, uint8_t request, uint16_t value,
                         uint16_t index, uint8_t *data, uint16_t len, size_t *got, int timeout_ms)
{
    if (!t || !got || (!data && len))
        return FC_DEV_E_INVALID;
    *got = 0;
    if (!t->ops->control)
        return FC_DEV_E_UNSUPPORTED;
    return t->ops->control(t, request_type, request, value, index, data, len, got, timeout_ms);
}

int fc_transport_reopen(fc_transport *t, int timeout_ms)
{
    if (!t)
        return FC_DEV_E_INVALID;
    return t->ops->reopen(t, timeout_ms);
}

void fc_transport_wake(fc_transport *t)
{
    if (t)
        t->ops->wake(t);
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
    if (t)
        t->ops->destroy(t);
}
