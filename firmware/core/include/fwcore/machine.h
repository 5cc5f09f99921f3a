/* machine.h — the device state machine of PROTOCOL.md, the fault latch, homed axes, outputs, host watchdog, reboot.
 * SPDX-License-Identifier: MIT
 *
 * States (fcproto/states.def): BOOT -> UNHOMED <-> IDLE <-> MOVING, UNHOMED/IDLE -> HOMING -> IDLE/UNHOMED,
 * any -> FAULT (latched fault code) and any -> ESTOP. Which requests each state accepts is the codec's table
 * (fcp_state_accepts); the server applies it before a handler runs. Rules this module implements:
 *   - UNHOMED vs IDLE: IDLE exactly when at least one axis is configured and every configured axis is homed.
 *   - A fault (limit switch outside homing, homing failure, host watchdog, interlock, driver, power, step overrun,
 *     corrupt configuration, internal) latches its code, aborts homing and motion (immediately for faults that
 *     make stepping unsafe, by decelerating for the host watchdog and the interlock), turns the aux outputs and
 *     the trigger off, forgets all homes and enters FAULT. The first fault wins until CLEAR_FAULT.
 *   - ESTOP (command or input): no step pulse after it is processed, aux outputs and trigger off, drivers
 *     disabled, homes forgotten. An ESTOP is never downgraded to FAULT.
 *   - CLEAR_FAULT leaves FAULT or ESTOP for UNHOMED unless the cause is still present (CAUSE_PERSISTS): e-stop
 *     button pressed, interlock open (when required), driver fault or power loss asserted, a fitted limit switch
 *     still pressed, or the axes still decelerating (BUSY).
 * Main loop only.
 */
#ifndef FWCORE_MACHINE_H
#define FWCORE_MACHINE_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/codes.h"
#include "fcproto/messages.h"
#include "fwcore/report.h"

/** What to do after the reboot request's ACK has left. */
enum machine_reboot { MACHINE_REBOOT_NONE = 0, MACHINE_REBOOT_RESET = 1, MACHINE_REBOOT_BOOTLOADER = 2 };

/** Longest wait for the ACK of REBOOT/DETACH to be taken by the port before rebooting anyway (us). */
#define MACHINE_REBOOT_WAIT_US 100000u

/** State machine data (main loop only). */
struct machine {
    uint8_t state;      /**< enum fcp_state */
    uint8_t fault;      /**< latched fcp_fault (FCP_FAULT_NONE = 0 when none) */
    uint8_t fault_axis; /**< axis of the latched fault, FCP_NONE_U8 if none */
    int32_t fault_detail;
    uint8_t homed;            /**< bit a: axis a homed since the last fault/e-stop/reconfiguration */
    uint8_t aux_out;          /**< FCP_AUX_OUT_* levels now */
    bool drivers_on;          /**< stepper drivers enabled */
    uint16_t watchdog_ms;     /**< host watchdog timeout, 0 = off */
    bool watchdog_fired;      /**< expired since the last valid request (fires once per silence) */
    uint64_t last_request_us; /**< device time of the last valid request */
    uint8_t reboot;           /**< enum machine_reboot pending */
    uint64_t reboot_since_us;
};

struct fw_core;

/** BOOT state, outputs safe, drivers enabled, watchdog from WATCHDOG_DEFAULT_MS. */
void machine_init(struct fw_core *c);
/** Change state (STATE_CHANGED event when it differs). */
void machine_set_state(struct fw_core *c, uint8_t state);
/** In UNHOMED or IDLE: pick the right one of the two from the configured and homed axes. */
void machine_settle_state(struct fw_core *c);
/** Latch fault `code` (see the file comment). `halt`: stop stepping at once instead of decelerating. */
void machine_fault(struct fw_core *c, uint8_t code, uint8_t axis, int32_t detail, bool halt);
/** Emergency stop (command or input). `from_input` also latches fault ESTOP_INPUT and sends a FAULT event. */
void machine_estop(struct fw_core *c, bool from_input);
/** CLEAR_FAULT: OK (now UNHOMED), CAUSE_PERSISTS (diag.detail = the asserted input bits) or BUSY. */
fcp_err_t machine_clear_fault(struct fw_core *c, int32_t *detail);
/** Aux outputs out = (out & ~mask) | (value & mask), applied to the pins. */
void machine_set_aux(struct fw_core *c, uint8_t mask, uint8_t value);
/** Aux outputs and trigger off (safe state); `drivers_off` also disables the stepper drivers. */
void machine_outputs_safe(struct fw_core *c, bool drivers_off);
/** A valid request arrived: restart the host watchdog. */
void machine_host_alive(struct fw_core *c);
/** Host watchdog and pending reboot. Returns true if the port's reset/enter_bootloader returned (simulator):
 *  the caller must then initialise the core again. */
bool machine_poll(struct fw_core *c);
/** Asserted input bits (HAL_IN_*, raw or debounced) that keep fault `fault` from being cleared. */
uint32_t machine_fault_cause(const struct fw_core *c, uint8_t fault);
/** Act on what homing or motion reported: SETTLE -> machine_settle_state, FAULT -> machine_fault. */
void machine_report(struct fw_core *c, struct fw_report r);
/** HOME request: homing_start, then HOMING and the first axis. Errors as homing_start. */
fcp_err_t machine_home(struct fw_core *c, uint8_t mask, fcp_diag_t *diag);
/** MOVE request: motion_submit; when nothing ran, MOVING and the move starts. Errors as motion_submit. */
fcp_err_t machine_move(struct fw_core *c, const fcp_move_msg_t *m, fcp_move_queued_msg_t *rsp, fcp_diag_t *diag);
/** STOP: end homing (-> UNHOMED) and decelerate the running move (motion_stop). */
void machine_stop(struct fw_core *c);
/** Sample and debounce the inputs (inputs_poll), then react while no motion interrupt samples them: e-stop
 *  pressed -> ESTOP at once (raw, not debounced: the safe side); driver fault / power lost (debounced) -> FAULT,
 *  halt; interlock open with INTERLOCK_REQUIRED (debounced) -> FAULT, decelerate; a fitted limit switch pressed
 *  (debounced) in IDLE, MOVING or HOMING (not the switch being homed) while the step interrupt is not sampling
 *  (between moves, settling) -> LIMIT_HIT + FAULT LIMIT. During stepping the interrupt samples every step and
 *  halts at once on any halt input (stepper.h). */
void machine_poll_inputs(struct fw_core *c);
/** React to inputs that halted the step interrupt (NOTICE_HALT bits): e-stop, power, driver, then limits. */
void machine_on_halt(struct fw_core *c, uint32_t bits, uint64_t time_us);

#endif /* FWCORE_MACHINE_H */
