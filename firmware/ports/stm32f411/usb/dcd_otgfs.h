/* The STM32F411 OTG_FS device controller driver (dcd_otgfs.c) behind the portable stack's dcd interface. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_PORT_DCD_OTGFS_H
#define FC_PORT_DCD_OTGFS_H

#include <stdbool.h>
#include <stdint.h>

#include "usb/dcd.h"

/* The operations usbd_init() gets (ctx unused: there is one controller). */
extern const struct dcd_ops dcd_otgfs_ops;

/* Bring the controller up in device mode, bind it to `dev` (its events go to the usbd_on_* functions of
   usb/usbd.h) and connect the pull-up. Returns false if the controller did not respond (then nothing is
   connected and no events arrive). */
bool dcd_otgfs_init(struct usbd *dev);

/* Connect (D+ pull-up on) or disconnect (soft disconnect) from the bus. */
void dcd_otgfs_connect(bool on);

/* The main loop's critical section (usb_lock.c): masks only the OTG_FS interrupt. */
uint32_t dcd_otgfs_lock(void *ctx);
void dcd_otgfs_unlock(void *ctx, uint32_t state);

#endif
