/* SPDX-License-Identifier: MIT */
/* Private to the libusb backend: finding and opening a controller by VID/PID and serial. */
#ifndef FILTERCAM_USB_INTERNAL_H
#define FILTERCAM_USB_INTERNAL_H

#include <libusb.h>

#include "filtercam/device.h"

/* Map a libusb error to an fc_result. */
int fc_usb_map_err(int libusb_err);

/*
 * Find the first controller (protocol VID/PID) whose serial equals `serial` (any if NULL/""), open it and
 * claim the protocol interface. On success *h is the handle and *info describes the device.
 * Returns FC_ERR_ACCESS when a candidate could not be opened for lack of permission and no other matched.
 */
int fc_usb_find_open(libusb_context *ctx, const char *serial, libusb_device_handle **h, fc_device_info *info);

/* As fc_usb_find_open, but claim nothing: for the safety channel's vendor requests to the device on EP0, which
 * usbfs passes without a claim (PROTOCOL.md 1.2), so they work while another program holds the interface. */
int fc_usb_find_open_unclaimed(libusb_context *ctx, const char *serial, libusb_device_handle **h, fc_device_info *info);

/* Release the interface and close the handle. */
void fc_usb_release_close(libusb_device_handle *h);

#endif
