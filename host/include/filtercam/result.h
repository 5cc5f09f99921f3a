/* Result codes shared by every function of libfiltercam, and their messages.
 * SPDX-License-Identifier: MIT
 *
 * Every public fc_ function returns an fc_result (FC_OK == 0). Codes are grouped by meaning, not by area,
 * so that callers (and the Python layer, which maps them to exceptions) can act on them generically.
 * Areas that need a new code add it at the end of this list, with a message in host/src/result.c.
 */
#ifndef FILTERCAM_RESULT_H
#define FILTERCAM_RESULT_H

#ifdef __cplusplus
extern "C" {
#endif

/** Result of a libfiltercam call; FC_OK is 0, everything else is an error. */
typedef enum fc_result {
    FC_OK = 0,
    FC_ERR_NULL_ARGUMENT = 1,   /**< a required pointer argument was NULL */
    FC_ERR_INVALID_ARGUMENT = 2,/**< an argument is out of range or inconsistent with another */
    FC_ERR_CAPACITY = 3,        /**< a caller-provided buffer (or a fixed-capacity struct) is too small */
    FC_ERR_NO_MEMORY = 4,       /**< an internal allocation failed */
    FC_ERR_NO_SOLUTION = 5,     /**< a system has no solution (e.g. no dual filter exists with that support) */
    FC_ERR_NUMERICAL = 6,       /**< a numerical method failed to converge or lost accuracy */
    FC_ERR_UNSUPPORTED = 7,     /**< the combination of options is valid but not implemented */
    FC_ERR_THREAD = 8,          /**< creating or joining a worker thread failed */
    FC_ERR_IO = 9,              /**< a read or write failed */
    FC_ERR_FORMAT = 10,         /**< malformed input data (file or message) */
    FC_ERR_TIMEOUT = 11,        /**< an operation did not complete in time */
    FC_ERR_DEVICE = 12,         /**< the device reported an error or behaved unexpectedly */
    FC_ERR_NO_DEVICE = 13,      /**< the device (camera, GPIO chip, controller) does not exist or is not connected */
    FC_ERR_ACCESS = 14,         /**< permission denied opening a device or file */
    FC_ERR_BUSY = 15,           /**< the device is in use by another program */
    FC_ERR_DISCONNECTED = 16,   /**< the device went away (unplugged, driver removed) during the call */
    FC_ERR_INTERRUPTED = 17,    /**< the call was cancelled (a signal, an interrupt or wake call) */
    FC_ERR_STATE = 18,          /**< the object is not in a state that allows this call (e.g. not streaming) */
    FC_ERR_NO_SPACE = 19,       /**< no space left on the device being written */
    FC_RESULT_COUNT_            /**< number of codes (not a code) */
} fc_result;

/** A static, human-readable, one-line English message for a result code (never NULL). */
const char *fc_result_message(fc_result r);

#ifdef __cplusplus
}
#endif
#endif
