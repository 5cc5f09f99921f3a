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
 *   sim     an in-process simulator (fcsim), for fast tests: a separate library, filtercam_sim
 *           (filtercam/transport_sim.h), so that libfiltercam itself carries no simulator.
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
 * Errors: FC_ERR_NO_DEVICE (none present / none with that serial), FC_ERR_ACCESS (permission denied:
 * fc_result_remedy names the udev rule), FC_ERR_BUSY (claimed elsewhere), FC_ERR_IO, FC_ERR_NO_MEMORY.
 */
FC_API fc_result fc_transport_open_usb(const char *serial, fc_transport **out);

/**
 * Connect to the filtercam-sim daemon listening on the Unix socket `path`.
 * Errors: FC_ERR_NO_DEVICE (nothing listening), FC_ERR_ACCESS (socket not ours), FC_ERR_IO.
 */
FC_API fc_result fc_transport_open_socket(const char *path, fc_transport **out);

/**
 * Open a transport from a spec string: "usb" (or NULL/""), "socket:PATH", "uart:PATH" (a tty or a Unix socket
 * carrying the byte stream; no serial-number match, no control transfers), or a spec added by a transport
 * library linked in addition, such as "sim" and "sim:realtime" (filtercam/transport_sim.h, library filtercam_sim,
 * after fc_transport_sim_register()). `serial` selects the controller for usb and socket (NULL: the first).
 * Errors: as the backend's open, FC_ERR_INVALID_ARGUMENT for an unknown spec.
 */
FC_API fc_result fc_transport_open_spec(const char *spec, const char *serial, fc_transport **out);

/**
 * Send `len` bytes as one bulk OUT transfer; waits at most timeout_ms (< 0: forever) for completion.
 * Errors: FC_ERR_TIMEOUT (transfer cancelled; nothing or part was sent), FC_ERR_DISCONNECTED, FC_ERR_IO.
 */
FC_API fc_result fc_transport_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms);

/**
 * Receive the bytes of one bulk IN transfer into buf (at most cap bytes; a longer transfer is an
 * FC_ERR_IO overflow) and store their number in *got. Waits at most timeout_ms (< 0: forever).
 * Errors: FC_ERR_AGAIN (nothing within the timeout), FC_ERR_INTERRUPTED (fc_transport_wake),
 * FC_ERR_DISCONNECTED (the device went away: call fc_transport_reopen), FC_ERR_IO.
 */
FC_API fc_result fc_transport_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms);

/**
 * Perform a vendor control transfer (bmRequestType per USB 2.0 §9.3; direction from its bit 7). For an IN
 * request `data` receives up to `len` bytes and *got their number; for OUT *got is set to len.
 * Errors: FC_ERR_UNSUPPORTED (backend without control transfers), FC_ERR_DISCONNECTED, FC_ERR_IO.
 */
FC_API fc_result fc_transport_control(fc_transport *t, uint8_t request_type, uint8_t request, uint16_t value,
                                      uint16_t index, uint8_t *data, uint16_t len, size_t *got, int timeout_ms);

/**
 * After FC_ERR_DISCONNECTED: drop the old connection and wait up to timeout_ms for the same controller
 * (same serial; for socket the same path) to come back, then open it again. Buffered input is discarded.
 * Errors: FC_ERR_NO_DEVICE (not back within the timeout), FC_ERR_INTERRUPTED, others as open.
 */
FC_API fc_result fc_transport_reopen(fc_transport *t, int timeout_ms);

/** Make a read or reopen blocked in another thread return FC_ERR_INTERRUPTED now. Thread-safe. */
FC_API void fc_transport_wake(fc_transport *t);

/** True while the transport believes the device is connected (cleared on a detected unplug). Thread-safe. */
FC_API int fc_transport_connected(const fc_transport *t);

/** The backend of this transport. */
FC_API fc_transport_kind fc_transport_get_kind(const fc_transport *t);

/** The connected controller's serial number ("" if the backend has none). Valid until close. */
FC_API const char *fc_transport_serial(const fc_transport *t);

/** A human-readable description of the endpoint, e.g. "usb 1-4 serial FC0001" or "socket /tmp/fc.sock". */
FC_API const char *fc_transport_describe(const fc_transport *t);

/** Close the connection and free the transport. NULL is ignored. */
FC_API void fc_transport_close(fc_transport *t);

#ifdef __cplusplus
}
#endif
#endif
