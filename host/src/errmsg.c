/* Error messages for functions with a (char *err, size_t errlen) out-parameter.
 * SPDX-License-Identifier: MIT */
#include "errmsg.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>

fc_result fc_fail(char *err, size_t errlen, fc_result r, const char *fmt, ...)
{
    if (err && errlen) {
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return r;
}

fc_result fc_result_from_errno(int e)
{
    switch (e) {
    case ENOSPC:
    case EDQUOT:
        return FC_ERR_NO_SPACE;
    case EACCES:
    case EPERM:
    case EROFS:
        return FC_ERR_ACCESS;
    case EBUSY:
        return FC_ERR_BUSY;
    case EINVAL:
        return FC_ERR_INVALID_ARGUMENT;
    case ENOMEM:
        return FC_ERR_NO_MEMORY;
    case EINTR:
        return FC_ERR_INTERRUPTED;
    default:
        return FC_ERR_IO;
    }
}
