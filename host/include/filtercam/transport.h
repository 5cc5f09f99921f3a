/* SPDX-License-Identifier: MIT */
/* The transport interface: one byte pipe to a controller (USB bulk OUT/IN), whatever carries it. */
#ifndef FILTERCAM_TRANSPORT_H
#define FILTERCAM_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/device.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * A transport moves the controller's USB-level traffic: bulk OUT transfers (host -> device), bulk IN
 * transfers (device -> host) and, where the backend has them, control transfers. It knows nothing of the
 * protocol above: fc_transport_write sends one bulk OUT transfer holding whole frames, fc_transport_read
 * returns the bytes of one bulk IN transfer (the caller's deframer reassembles frames).
 *
 * Backends, one folder each under host/src/transport/:
 *   usb     libusb-1.0, asynchronous bulk transfers serviced by an event thread, hotplug-assisted reconnection;
 *   socket  the filtercam-sim daemon's Unix socket (the same USB-level traffic, framed per transfer);
 *   sim     an in-process simulator (fcsim), for fast tests;
 *   uart    the same frames as one byte stream over a serial line: a tty, or an emulator's serial port on a
 *           Unix socket (the cross-compiled firmware under QEMU, tests/firmware_port/qemu_fil.py).
 *
 * Thread-safety: fc_transport_write may be called from any number of threads (writes are serialised);
 * fc_transport_read and fc_transport_reopen must be called from one thread at a time (the reader);
 * fc_transport_wake may be called from any thread, any time, including from a signal-free context while
 * another thread is blocked in read; fc_transport_close must be the last call, with no call in progress.
 */
typedef struct fc_transport fc_transport;

/** Which backend a transport uses. */
typedef enum fc_transport_kind {
    FC_TRANSPORT_USB = 0,
    FC_TRANSPORT_SOCKET = 1,
    FC_TRANSPORT_SIM = 2,
    FC_TRANSPORT_UART = 3,
} fc_transport_kind;

/**
 * Open the first controller whose serial number equals `serial` (any controller when serial is NULL or "")
 * through libusb, claim its interface and start the event thread.
 * Errors: FC_DEV_E_NO_DEVICE (none present / none with that serial), FC_DEV_E_ACCESS (permission denied:
 * fc_dev_remedy names the udev rule), FC_DEV_E_BUSY (claimed elsewhere), FC_DEV_E_IO, FC_DEV_E_NOMEM.
 */
int fc_transport_open_usb(const char *serial, fc_transport **out);

/**
 * Connect to the filtercam-sim daemon listening on the Unix socket `path`.
 * Errors: FC_DEV_E_NO_DEVICE (nothing listening), FC_DEV_E_ACCESS (socket not ours), FC_DEV_E_IO.
 */
int fc_transport_open_socket(const char *path, fc_transport **out);

struct fcsim;

/**
 * Attach to an in-process simulated controller created by the caller (fcsim_create), which stays the
 * caller's: it must outlive the transport. The transport drives the simulator (fcsim_run) from its read
 * and write calls; the caller may observe it and inject faults concurrently (fcsim serialises calls).
 * Errors: FC_DEV_E_NO_DEVICE (simulated device not attached), FC_DEV_E_NOMEM.
 */
int fc_transport_open_sim(struct fcsim *sim, fc_transport **out);

/** The simulator behind a sim transport (owned or borrowed), NULL for other backends. */
struct fcsim *fc_transport_sim_handle(fc_transport *t);

/**
 * Open a transport from a spec string: "usb" (or NULL/""), "socket:PATH", "uart:PATH" (a tty or a Unix socket
 * carrying the byte stream; no serial-number match, no control transfers), "sim" (a new in-process simulator
 * owned by the transport, virtual clock faster than real time) or "sim:realtime" (the same, clock following
 * CLOCK_MONOTONIC). `serial` selects the controller for usb and socket (NULL: the first).
 * Errors: as the backend's open, FC_DEV_E_INVALID for an unknown spec.
 */
int fc_transport_open_spec(const char *spec, const char *serial, fc_transport **out);

/**
 * Send `len` bytes as one bulk OUT transfer; waits at most timeout_ms (< 0: forever) for completion.
 * Errors: FC_DEV_E_TIMEOUT (transfer cancelled; nothing or part was sent), FC_DEV_E_DISCONNECTED, FC_DEV_E_IO.
 */
int fc_transport_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms);

/**
 * Receive the bytes of one bulk IN transfer into buf (at most cap bytes; a longer transfer is an
 * FC_DEV_E_IO overflow) and store their number in *got. Waits at most timeout_ms (< 0: forever).
 * Errors: FC_DEV_E_EMPTY (nothing within the timeout), FC_DEV_E_INTERRUPTED (fc_transport_wake),
 * FC_DEV_E_DISCONNECTED (the device went away: call fc_transport_reopen), FC_DEV_E_IO.
 */
int fc_transport_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms);

/**
 * Perform a vendor control transfer (bmRequestType per USB 2.0 §9.3; direction from its bit 7). For an IN
 * request `data` receives up to `len` bytes and *got their number; for OUT *got is set to len.
 * Errors: FC_DEV_E_UNSUPPORTED (backend without control transfers), FC_DEV_E_DISCONNECTED, FC_DEV_E_IO.
 */
int fc_transport_control(fc_transport *t, uint8_t request_type, uint8_t request, uint16_t value,
                         uint16_t index, uint8_t *data, uint16_t len, size_t *got, int timeout_ms);

/**
 * After FC_DEV_E_DISCONNECTED: drop the old connection and wait up to timeout_ms for the same controller
 * (same serial; for socket the same path) to come back, then open it again. Buffered input is discarded.
 * Errors: FC_DEV_E_NO_DEVICE (not back within the timeout), FC_DEV_E_INTERRUPTED, others as open.
 */
int fc_transport_reopen(fc_transport *t, int timeout_ms);

/** Make a read or reopen blocked in another thread return FC_DEV_E_INTERRUPTED now. Thread-safe. */
void fc_transport_wake(fc_transport *t);

/** True while the transport believes the device is connected (cleared on a detected unplug). Thread-safe. */
int fc_transport_connected(const fc_transport *t);

/** The backend of this transport. */
fc_transport_kind fc_transport_get_kind(const fc_transport *t);

/** The connected controller's serial number ("" if the backend has none). Valid until close. */
const char *fc_transport_serial(const fc_transport *t);

/** A human-readable description of the endpoint, e.g. "usb 1-4 serial FC0001" or "socket /tmp/fc.sock". */
const char *fc_transport_describe(const fc_transport *t);

/** Close the connection and free the transport. NULL is ignored. */
void fc_transport_close(fc_transport *t);

#ifdef __cplusplus
}
#endif
#endif
