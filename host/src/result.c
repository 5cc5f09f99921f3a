/* Messages for the shared result codes of host/include/filtercam/result.h.
 * SPDX-License-Identifier: MIT */
#include "filtercam/result.h"

const char *fc_result_message(fc_result r)
{
    switch (r) {
    case FC_OK: return "success";
    case FC_ERR_NULL_ARGUMENT: return "a required pointer argument is NULL";
    case FC_ERR_INVALID_ARGUMENT: return "an argument is out of range or inconsistent";
    case FC_ERR_CAPACITY: return "a buffer or fixed-capacity structure is too small";
    case FC_ERR_NO_MEMORY: return "out of memory";
    case FC_ERR_NO_SOLUTION: return "the system has no solution";
    case FC_ERR_NUMERICAL: return "a numerical method failed or lost accuracy";
    case FC_ERR_UNSUPPORTED: return "this combination of options is not supported";
    case FC_ERR_THREAD: return "creating or joining a worker thread failed";
    case FC_ERR_IO: return "input/output error";
    case FC_ERR_FORMAT: return "malformed input data";
    case FC_ERR_TIMEOUT: return "operation timed out";
    case FC_ERR_DEVICE: return "device error";
    case FC_ERR_NO_DEVICE: return "no such device, or it is not connected";
    case FC_ERR_ACCESS: return "permission denied";
    case FC_ERR_BUSY: return "the device is in use by another program";
    case FC_ERR_DISCONNECTED: return "the device was disconnected";
    case FC_ERR_INTERRUPTED: return "interrupted";
    case FC_ERR_STATE: return "not allowed in the current state";
    case FC_ERR_NO_SPACE: return "no space left on the device";
    case FC_RESULT_COUNT_: break;
    }
    return "unknown result code";
}
