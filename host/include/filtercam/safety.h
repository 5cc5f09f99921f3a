/* SPDX-License-Identifier: MIT */
/* The safety channel: stop the gantry and read its status while another program holds the controller. */
#ifndef FILTERCAM_SAFETY_H
#define FILTERCAM_SAFETY_H

#include <stddef.h>
#include <stdint.h>

#include "fcproto/messages.h"
#include "filtercam/export.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * One program at a time holds a controller (fc_gantry: the protocol interface over USB, the claim on the
 * simulator daemon). The safety channel reaches the same controller beside that session, through the vendor
 * requests on endpoint 0 that PROTOCOL.md 1.2 defines (STOP / ESTOP, and the STATUS_RSP payload), which need no
 * claim: a second terminal can always stop a gantry that another program drives, and see where it is.
 *
 * Over USB it opens the device without claiming any interface; over the daemon's socket it opens a connection
 * without a claim; for an in-process simulator it talks to the fcsim handle directly. Calls are synchronous, one
 * control transfer each, thread-safe per handle. STOP/ESTOP are executed by the controller like the protocol
 * requests (same state rules; the session holder sees the usual events); nothing is retransmitted: a control
 * transfer either completes or fails with an error.
 */
typedef struct fc_safety fc_safety;

/** Open the safety channel to the controller at `spec` ("usb" or NULL, "socket:PATH") with serial `serial`
 *  (NULL/"": the only one). Errors: FC_ERR_NO_DEVICE, FC_ERR_ACCESS, FC_ERR_INVALID_ARGUMENT (an unknown spec, or
 *  "sim": a private in-process simulator has no second client; fc_safety_open_sim of filtercam/transport_sim.h
 *  reaches one the caller owns), FC_ERR_NO_MEMORY. */
FC_API fc_result fc_safety_open(const char *spec, const char *serial, fc_safety **out);

/** Send FCP_MSG_STOP or FCP_MSG_ESTOP. Errors: FC_ERR_INVALID_ARGUMENT (another id), FC_ERR_UNSUPPORTED (the
 *  controller's firmware has no safety channel: it STALLed), FC_ERR_DISCONNECTED, FC_ERR_IO, FC_ERR_TIMEOUT. */
FC_API fc_result fc_safety_send(fc_safety *s, uint8_t request_id);

/** Read the status (the controller's STATUS_RSP as of its last main-loop pass). Errors as fc_safety_send, and
 *  FC_ERR_PROTOCOL if the answer is not a valid STATUS_RSP payload. */
FC_API fc_result fc_safety_status(fc_safety *s, fcp_status_rsp_msg_t *out);

/** The controller's serial number and a description ("usb 1-4 serial ...", "socket PATH #0 serial ..."). */
FC_API const char *fc_safety_serial(const fc_safety *s);
FC_API const char *fc_safety_describe(const fc_safety *s);

/** Close the channel. NULL is ignored. */
FC_API void fc_safety_close(fc_safety *s);

#ifdef __cplusplus
}
#endif
#endif
