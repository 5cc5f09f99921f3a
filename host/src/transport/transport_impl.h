/* SPDX-License-Identifier: MIT */
/* The backend side of the transport interface: each backend fills one fc_transport_ops table. */
#ifndef FILTERCAM_TRANSPORT_IMPL_H
#define FILTERCAM_TRANSPORT_IMPL_H

#include "filtercam/transport.h"

/* Operations of one backend; semantics and errors exactly as the public fc_transport_* functions. */
typedef struct fc_transport_ops {
    int (*write)(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms);
    int (*read)(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms);
    int (*control)(fc_transport *t, uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                   uint8_t *data, uint16_t len, size_t *got, int timeout_ms); /* NULL: unsupported */
    int (*reopen)(fc_transport *t, int timeout_ms);
    void (*wake)(fc_transport *t);
    int (*connected)(const fc_transport *t);
    void (*destroy)(fc_transport *t); /* frees the backend state and the fc_transport itself */
} fc_transport_ops;

/* Common header of every backend's state; backends embed it as their first member. */
struct fc_transport {
    const fc_transport_ops *ops;
    fc_transport_kind kind;
    char serial[64];
    char describe[224];
};

/* Backend constructors (transport.c dispatches the public opens to these). */
fc_result fc_transport_usb_open(const char *serial, fc_transport **out);
fc_result fc_transport_socket_open(const char *path, const char *serial, fc_transport **out);
fc_result fc_transport_uart_open(const char *path, fc_transport **out);

/* A transport library linked beside libfiltercam (filtercam_sim) adds the specs it opens: fc_transport_open_spec
 * calls `open` for a spec equal to `spec` (a static string). Idempotent for the same pair; FC_ERR_CAPACITY when
 * the table is full. */
typedef fc_result (*fc_transport_spec_open)(const char *spec, fc_transport **out);
fc_result fc_transport_add_spec(const char *spec, fc_transport_spec_open open);

#endif
