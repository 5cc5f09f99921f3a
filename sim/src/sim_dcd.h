/* sim_dcd: the simulator's in-process USB host controller — a dcd (firmware/usb/dcd.h) for the firmware's own USB
 * stack, driven by the host side of the fcsim API: control transfers, bulk packets, attach (bus reset and
 * enumeration) and detach.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_SIM_DCD_H
#define FCSIM_SIM_DCD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "byte_fifo.h"
#include "fcsim/sim.h"
#include "usb/usbd.h"

/** One endpoint as the host controller sees it. */
struct sim_dcd_ep {
    bool open, busy, stalled;
    uint8_t *buf; /**< the transfer the device started (ep_xfer) */
    uint16_t len;
};

/** The host controller and the bus to one device. */
struct sim_dcd {
    struct usbd *dev;
    bool attached;                   /**< the host sees the device */
    struct sim_dcd_ep in[2], out[2]; /**< endpoints 0 and 1 */
    struct byte_fifo out_pending;    /**< bulk OUT bytes the host sent that the device has not received yet */
};

/** The operations for usbd_init (ctx: the struct sim_dcd). */
extern const struct dcd_ops sim_dcd_ops;

/** Bind to dev (already usbd_init'ed with sim_dcd_ops and this ctx); detached. */
void sim_dcd_init(struct sim_dcd *d, struct usbd *dev);

/** Cable in: bus reset, then the host enumerates (SET_ADDRESS, SET_CONFIGURATION 1) as Linux does. */
void sim_dcd_attach(struct sim_dcd *d);

/** Cable out: the device sees a bus reset (its queues are dropped), the host sees nothing. */
void sim_dcd_detach(struct sim_dcd *d);

/** A control transfer (semantics of fcsim_control): FC_ERR_NO_DEVICE, FC_ERR_STALL or the byte count. */
int sim_dcd_control(struct sim_dcd *d, const struct fcsim_setup *s, uint8_t *data);

/** Host side of bulk OUT: true if the endpoint is halted. */
bool sim_dcd_out_halted(const struct sim_dcd *d);

/** Hand pending OUT bytes to the device packet by packet while its endpoint accepts them. */
void sim_dcd_pump_out(struct sim_dcd *d);

/** A bulk IN transfer (semantics of fcsim_bulk_in). */
int sim_dcd_bulk_in(struct sim_dcd *d, uint8_t *buf, size_t cap);

/** True while the device has a bulk IN packet waiting for the host. */
bool sim_dcd_in_pending(const struct sim_dcd *d);

#endif
