/* SPDX-License-Identifier: MIT */
/* The safety channel's backend hook: how filtercam_sim adds the in-process simulator (libfiltercam has none). */
#ifndef FILTERCAM_SAFETY_INTERNAL_H
#define FILTERCAM_SAFETY_INTERNAL_H

#include <stdint.h>

#include "filtercam/safety.h"

/* One vendor control request to the device (device recipient, wIndex 0); returns the data-stage length or a
 * negative fc_result (FC_ERR_STALL when refused, FC_ERR_NO_DEVICE when the device is not there). */
typedef fc_result (*fc_safety_control_fn)(void *ctx, uint8_t request_type, uint8_t request, uint16_t value,
                                          uint8_t *data, uint16_t len);

/* A safety channel over `control` (ctx is passed back; it must outlive the channel). */
fc_result fc_safety_open_backend(fc_safety_control_fn control, void *ctx, const char *describe, fc_safety **out);

#endif
