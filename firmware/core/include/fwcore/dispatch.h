/* dispatch.h — protocol requests to handlers: the fcp_server callbacks of the core.
 * SPDX-License-Identifier: MIT
 * The codec's server (fcproto/server.h) decodes, range-checks, answers retransmissions from its replay cache
 * (so a retransmitted command is never executed twice), refuses requests the current state does not accept
 * (ERROR BAD_STATE) and encodes the response; these callbacks execute what is left. Main loop only. */
#ifndef FWCORE_DISPATCH_H
#define FWCORE_DISPATCH_H

#include "fcproto/server.h"
#include "hal.h"

/** fcp_handler_fn of the core: ctx is the struct fw_core. */
fcp_err_t dispatch_request(void *ctx, const fcp_msg_t *req, fcp_msg_t *rsp, fcp_diag_t *diag);
/** fcp_status_fn of the core: state and queue occupancy. */
void dispatch_status(void *ctx, fcp_server_status_t *st);
/** fw_core_safety_request bits. */
#define FW_SAFETY_STOP  0x01u
#define FW_SAFETY_ESTOP 0x02u
struct fw_core;
/** Execute the pending FW_SAFETY_* requests (ESTOP wins: it includes the stop) as their protocol requests would. */
void dispatch_safety(struct fw_core *c, uint8_t bits);
/** The status as a packed STATUS_RSP payload of FW_STATUS_PAYLOAD bytes. */
void dispatch_status_payload(const struct fw_core *c, uint8_t *out);
/** Capability bits (FCP_CAP_*) of this controller, from what the port provides. */
uint32_t dispatch_capabilities(const struct hal_ops *hal);

#endif /* FWCORE_DISPATCH_H */
