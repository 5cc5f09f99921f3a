/* dcd_raw_gadget: a device controller driver (firmware/usb/dcd.h) for Linux raw_gadget — the firmware's USB stack
 * on a real UDC (dummy_hcd in the VM tier), seen by a real Linux host stack.
 * SPDX-License-Identifier: MIT
 *
 * raw_gadget's ioctls block, so the driver runs three threads per bus session (EP0 events, bulk OUT reads, bulk IN
 * writes) plus a supervisor that opens and closes sessions when the board connects or leaves the bus. Every call
 * into the stack goes through fcsim_usb_event(), i.e. under the simulator's lock, as an interrupt would. The UDC
 * answers SET_ADDRESS and the endpoint-halt feature requests itself; the stack sees the rest of chapter 9. */
#ifndef FCSIM_DCD_RAW_GADGET_H
#define FCSIM_DCD_RAW_GADGET_H

#include <stdbool.h>

#include "fcsim/sim.h"
#include "usb/dcd.h"

struct raw_gadget;

/** The operations to give fcsim_create_on() with the raw_gadget handle as ctx. */
extern const struct dcd_ops raw_gadget_ops;

/** A driver for UDC `driver` / `device` (e.g. "dummy_udc", "dummy_udc.0"); `wake_fd` is written one byte after
 *  every USB event so the caller's loop re-reads the simulator's next deadline. NULL on allocation failure. */
struct raw_gadget *raw_gadget_new(const char *driver, const char *device, int wake_fd);

/** Bind to the simulator created with it; sessions start only then. */
void raw_gadget_bind(struct raw_gadget *rg, struct fcsim *sim);

/** The last session error ("" if none), e.g. a missing /dev/raw-gadget. */
const char *raw_gadget_error(struct raw_gadget *rg);

/** End the session (the host sees the device leave) and the threads; frees rg. */
void raw_gadget_free(struct raw_gadget *rg);

#endif
