/* The errors of the libgpiod backends: errno to result code and the chip and line lookup failures both generations
 * share (a leaf: it calls nothing of fc_gpio or the backends).
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gpio/gpio_errors.h"

#include <errno.h>
#include <string.h>

#include "errmsg.h"

fc_result gpio_errno_result(int e)
{
    switch (e) {
    case ENOENT:
    case ENODEV:
    case ENXIO:
    case ENOTTY:
        return FC_ERR_NO_DEVICE;
    default:
        return fc_result_from_errno(e);
    }
}

fc_result gpio_fail_chip_open(const char *path, int e, char *err, size_t errlen)
{
    return fc_fail(err, errlen, gpio_errno_result(e), "cannot open GPIO chip %s: %s", path, strerror(e));
}

fc_result gpio_fail_line_name(const char *path, const char *name, int e, char *err, size_t errlen)
{
    return fc_fail(err, errlen, e == ENOENT || e == 0 ? FC_ERR_NO_DEVICE : gpio_errno_result(e),
                   "GPIO chip %s has no line named \"%s\" (gpioinfo lists the names)", path, name);
}

fc_result gpio_fail_request(const char *path, const char *name, int e, char *err, size_t errlen)
{
    return fc_fail(err, errlen, gpio_errno_result(e), "cannot request line \"%s\" of GPIO chip %s: %s%s", name, path,
                   strerror(e), e == EBUSY ? " (another program holds it: see gpioinfo)" : "");
}
