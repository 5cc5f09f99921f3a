/* SPDX-License-Identifier: MIT */
/* Device layer basics of libfiltercam: the udev rule name and controller discovery. */
#ifndef FILTERCAM_DEVICE_H
#define FILTERCAM_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Every fc_transport_* and fc_gantry_* call returns an fc_result (filtercam/result.h): 0 success, < 0 a host-side
 * FC_ERR_*, > 0 the protocol error code the controller refused a command with. */

/** The udev rule file name and install command printed with FC_ERR_ACCESS. */
#define FC_DEV_UDEV_RULE "70-filtercam.rules"

/** One controller found on the USB bus. */
typedef struct fc_device_info {
    uint16_t vid, pid;    /**< USB vendor / product id */
    uint8_t bus, address; /**< libusb bus number and device address */
    char serial[64];      /**< iSerialNumber string; "" when it could not be read (see access) */
    char product[64];     /**< iProduct string, "" when unreadable */
    fc_result access;     /**< FC_OK if the device could be opened, else why not (e.g. FC_ERR_ACCESS) */
} fc_device_info;

/**
 * List the filtercam controllers on the USB bus (matched by the protocol's VID/PID).
 * Fills at most `cap` entries of `out` and stores the number found (which may exceed cap) in *count.
 * Devices that cannot be opened are still listed, with `access` set. Thread-safe (uses its own libusb context).
 */
FC_API fc_result fc_device_list(fc_device_info *out, size_t cap, size_t *count);

#ifdef __cplusplus
}
#endif
#endif
