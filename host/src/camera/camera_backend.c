/* What every camera backend uses from the core: error messages, URI options, the trigger-mode names. Compiled
 * into libfiltercam and, once more, into the libcamera module (which libfiltercam loads with dlopen and which
 * therefore carries its own copy instead of needing libfiltercam's hidden internal symbols).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera_impl.h"

const char *fc_trigger_mode_name(fc_trigger_mode m)
{
    switch (m) {
    case FC_TRIGGER_FREE_RUN:
        return "free-run";
    case FC_TRIGGER_EXTERNAL:
        return "external";
    case FC_TRIGGER_PULSE_WIDTH:
        return "pulse-width";
    }
    return "unknown";
}

void fc_camera_copy_err(char *err, size_t errlen, const char *msg)
{
    if (err && errlen > 0) {
        snprintf(err, errlen, "%s", msg);
    }
}

fc_result fc_camera_fail(fc_camera *cam, fc_result rc, const char *fmt, ...)
{
    int n = snprintf(cam->err, sizeof cam->err, "camera %s: ", cam->desc.uri);
    if (n < 0 || (size_t)n >= sizeof cam->err) {
        return rc;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cam->err + n, sizeof cam->err - (size_t)n, fmt, ap);
    va_end(ap);
    return rc;
}

fc_result fc_camera_fail_pulse_width_unknown(fc_camera *cam)
{
    return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                          "pulse-width trigger mode needs the exposure: the width of "
                          "the trigger pulses the controller will fire");
}

fc_result fc_camera_parse_options(fc_camera *cam, const char *options,
                                  fc_result (*fn)(fc_camera *cam, const char *key, const char *value, void *ctx),
                                  void *ctx)
{
    if (!options) {
        return FC_OK;
    }
    const char *p = options;
    while (*p) {
        const char *end = strchr(p, '&');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        char pair[256];
        if (len >= sizeof pair) {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option '%.40s…' is too long", p);
        }
        memcpy(pair, p, len);
        pair[len] = '\0';
        if (len > 0) {
            char *eq = strchr(pair, '=');
            if (!eq || eq == pair) {
                return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option '%s' is not of the form key=value", pair);
            }
            *eq = '\0';
            fc_result rc = fn(cam, pair, eq + 1, ctx);
            if (rc != FC_OK) {
                return rc;
            }
        }
        p += len;
        if (*p == '&') {
            p++;
        }
    }
    return FC_OK;
}

fc_result fc_camera_option_double(fc_camera *cam, const char *key, const char *value, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(value, &end);
    if (errno != 0 || end == value || *end != '\0' || !isfinite(v)) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option %s=%s is not a number", key, value);
    }
    *out = v;
    return FC_OK;
}

fc_result fc_camera_option_u32(fc_camera *cam, const char *key, const char *value, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    unsigned long long v = strtoull(value, &end, 10);
    if (errno != 0 || end == value || *end != '\0' || value[0] == '-' || v > UINT32_MAX) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option %s=%s is not a non-negative integer", key, value);
    }
    *out = (uint32_t)v;
    return FC_OK;
}
