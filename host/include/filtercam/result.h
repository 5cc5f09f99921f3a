/* Result codes of every libfiltercam function (optics, transports, device layer, simulator): one convention.
 * SPDX-License-Identifier: MIT
 *
 * An fc_result is a 32-bit signed integer:
 *   0 (FC_OK)  success;
 *   < 0        a host-side failure, one of enum fc_result_code below (one table: host/src/result.c);
 *   > 0        the protocol error code a controller refused a command with (protocol/include/fcproto/errors.def,
 *              the codes with wire = 1), passed through unchanged.
 * fc_result_name / fc_result_message / fc_result_remedy give the name, a one-line message and what the user should
 * do, for both ranges. Callers (and the Python layer, which maps codes to exceptions BY NAME) act on the names only;
 * the numbers are not part of the API. A new code goes at the end of the list, with its text in host/src/result.c.
 */
#ifndef FILTERCAM_RESULT_H
#define FILTERCAM_RESULT_H

#include <stdint.h>

#include "filtercam/export.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Result of a libfiltercam call: FC_OK, a negative fc_result_code, or a positive protocol error code. */
typedef int32_t fc_result;

/** The host-side result codes. */
enum fc_result_code {
    FC_OK = 0,
    FC_ERR_NULL_ARGUMENT = -1,    /**< a required pointer argument was NULL */
    FC_ERR_INVALID_ARGUMENT = -2, /**< an argument is out of range or inconsistent with another */
    FC_ERR_CAPACITY = -3,         /**< a caller-provided buffer (or a fixed-capacity struct) is too small */
    FC_ERR_NO_MEMORY = -4,        /**< an internal allocation failed */
    FC_ERR_NO_SOLUTION = -5,      /**< a system has no solution (e.g. no dual filter exists with that support) */
    FC_ERR_NUMERICAL = -6,        /**< a numerical method failed to converge or lost accuracy */
    FC_ERR_UNSUPPORTED = -7,      /**< valid but not implemented, or the device lacks the capability */
    FC_ERR_THREAD = -8,           /**< creating or joining a worker thread failed */
    FC_ERR_IO = -9,               /**< a read or write (file, USB, socket) failed */
    FC_ERR_FORMAT = -10,          /**< malformed input data (file or message) */
    FC_ERR_TIMEOUT = -11,         /**< an operation did not complete in time */
    FC_ERR_DEVICE = -12,          /**< the device reported an error or behaved unexpectedly */
    FC_ERR_NO_DEVICE = -13,       /**< the device (camera, GPIO chip, controller) does not exist or is not connected */
    FC_ERR_ACCESS = -14,          /**< permission denied opening a device or file */
    FC_ERR_BUSY = -15,            /**< the device is in use by another program */
    FC_ERR_DISCONNECTED = -16,  /**< the device went away (unplugged, driver removed, daemon stopped) during the call */
    FC_ERR_INTERRUPTED = -17,   /**< the call was cancelled (a signal, an interrupt or wake call) */
    FC_ERR_STATE = -18,         /**< the object is not in a state that allows this call (e.g. not streaming) */
    FC_ERR_NO_SPACE = -19,      /**< no space left on the device being written */
    FC_ERR_PROTOCOL = -20,      /**< the peer sent something its protocol does not allow */
    FC_ERR_VERSION = -21,       /**< host and device speak different protocol major versions */
    FC_ERR_CLOSED = -22,        /**< the handle is being closed */
    FC_ERR_AGAIN = -23,         /**< nothing available yet (queue empty, endpoint not ready): try again later */
    FC_ERR_STALL = -24,         /**< a USB endpoint stalled: request not supported or endpoint halted */
    FC_ERR_RANGE = -25,         /**< an index is out of range (axis, input, controller, log entry) */
    FC_ERR_LAST_ = FC_ERR_RANGE /**< the most negative code (not a code) */
};

/** Symbolic name of a result code ("FC_ERR_ACCESS", or the protocol's name such as "OUT_OF_TRAVEL"); never NULL. */
FC_API const char *fc_result_name(fc_result r);

/** A static, human-readable, one-line English message for a result code; never NULL. */
FC_API const char *fc_result_message(fc_result r);

/** What the user should do about a result code, one or two sentences; "" when there is nothing to do. */
FC_API const char *fc_result_remedy(fc_result r);

#ifdef __cplusplus
}
#endif
#endif
