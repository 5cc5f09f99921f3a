/* report.h — what homing.c and motion.c hand up to the machine instead of calling it.
 * SPDX-License-Identifier: MIT
 *
 * The machine (machine.c) supervises: it calls down into homing, motion and inputs, never the reverse. An entry
 * point of homing or motion that can end its sequence or fail returns a `struct fw_report`; its caller (machine.c,
 * or core.c for the step interrupt's notices and the main loop's polls) hands it to machine_report() at once, in the
 * same main-loop call, so the order of state changes and events is the one the modules produced when they called
 * the machine themselves. A call chain produces at most one report: the module returns as soon as it has one.
 * Main loop only; plain values, no queue.
 */
#ifndef FWCORE_REPORT_H
#define FWCORE_REPORT_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/codes.h"

enum fw_report_kind {
    FW_REPORT_NONE = 0,   /**< nothing for the machine */
    FW_REPORT_SETTLE = 1, /**< the sequence is over: pick UNHOMED or IDLE (machine_settle_state) */
    FW_REPORT_FAULT = 2   /**< latch fault `fault` (machine_fault with axis, detail, halt) */
};

struct fw_report {
    uint8_t kind;  /**< enum fw_report_kind */
    uint8_t fault; /**< fcp_fault of FW_REPORT_FAULT */
    uint8_t axis;  /**< axis of the fault, FCP_NONE_U8 if none */
    bool halt;     /**< stop stepping at once instead of decelerating */
    int32_t detail;
};

static inline struct fw_report fw_report_none(void)
{
    struct fw_report r = {FW_REPORT_NONE, FCP_FAULT_NONE, FCP_NONE_U8, false, 0};
    return r;
}

static inline struct fw_report fw_report_settle(void)
{
    struct fw_report r = {FW_REPORT_SETTLE, FCP_FAULT_NONE, FCP_NONE_U8, false, 0};
    return r;
}

static inline struct fw_report fw_report_fault(uint8_t fault, uint8_t axis, int32_t detail, bool halt)
{
    struct fw_report r = {FW_REPORT_FAULT, fault, axis, halt, detail};
    return r;
}

#endif /* FWCORE_REPORT_H */
