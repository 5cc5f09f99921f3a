/* Error messages for functions with a (char *err, size_t errlen) out-parameter: format, store, return the code.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_SRC_ERRMSG_H
#define FILTERCAM_SRC_ERRMSG_H

#include <stddef.h>

#include "filtercam/result.h"

/** Write the printf-formatted message into err (if err and errlen are non-zero) and return r. */
fc_result fc_fail(char *err, size_t errlen, fc_result r, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/** The fc_result of an errno value that says nothing about a device (files, memory, signals, permissions); a
 * caller that talks to a device maps the device-absent errnos (ENOENT, ENODEV, …) itself first. */
fc_result fc_result_from_errno(int e);

#endif
