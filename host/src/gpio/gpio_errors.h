/* The errors of the libgpiod backends (gpio_errors.c), below both fc_gpio and the backends.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_GPIO_ERRORS_H
#define FILTERCAM_GPIO_ERRORS_H

#include <stddef.h>

#include "filtercam/result.h"

/** errno of a failed libgpiod call → result code. */
fc_result gpio_errno_result(int e);

/** The failures of gpio_backend_request's chip lookup, shared by both generations: opening the chip at path failed
 *  with errno e; or the chip has no line called name (e: errno after the lookup). err names chip and line. */
fc_result gpio_fail_chip_open(const char *path, int e, char *err, size_t errlen);
fc_result gpio_fail_line_name(const char *path, const char *name, int e, char *err, size_t errlen);
/** Requesting the line failed with errno e. */
fc_result gpio_fail_request(const char *path, const char *name, int e, char *err, size_t errlen);

#endif
