/* core.h — public API of the portable firmware core (target fwcore): one controller = one struct fw_core.
 * SPDX-License-Identifier: MIT
 *
 * A port (or the simulator, or a test) allocates a `struct fw_core` (static storage on the MCU; any storage in a
 * simulator, several per process), fills a `struct hal_ops` (firmware/hal/hal.h) and calls:
 *
 *   fw_core_init(core, ops)          once at boot, before enabling the interrupts that call into the core;
 *   fw_core_poll(core)               forever from the main loop (protocol, events, watchdogs, config);
 *   fw_core_step_isr(core)           from the step-timer interrupt whenever the armed time is reached;
 *   fw_core_link_rx(core, data, n)   with bytes the host sent (USB OUT callback: interrupt context is fine);
 *   fw_core_input_isr(core)          optionally from an input-change (EXTI) interrupt, for instant e-stop;
 *   fw_core_link_reset(core)         optionally when the link was reset or re-enumerated (drops partial frames);
 *   fw_core_safety_request(core, id) and fw_core_status_snapshot(core) from a second channel (USB: vendor control
 *                                    requests on EP0), so another program can stop the gantry and read its status
 *                                    while one holds the protocol interface (PROTOCOL.md 1.2).
 *
 * The core holds no global or static mutable data and never allocates: everything is in the struct, so its size
 * is the core's RAM (fw_core_sizeof() reports it to ports printing a memory map).
 */
#ifndef FWCORE_CORE_H
#define FWCORE_CORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fcproto/messages.h"
#include "fcproto/server.h"
#include "fcproto/stream.h"
#include "fwcore/config.h"
#include "fwcore/homing.h"
#include "fwcore/inputs.h"
#include "fwcore/link.h"
#include "fwcore/machine.h"
#include "fwcore/motion.h"
#include "fwcore/stepper.h"
#include "fwcore/store.h"
#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Firmware version reported by IDENTIFY_RSP. */
#define FW_VERSION_MAJOR 0
#define FW_VERSION_MINOR 1
#define FW_VERSION_PATCH 0

/** Bytes of a STATUS_RSP payload (PROTOCOL.md 4.2), the size of fw_core_status_snapshot(). */
#define FW_STATUS_PAYLOAD 36u

/** Result of fw_core_init. */
enum fw_core_init_result {
    FW_CORE_INIT_OK = 0,
    FW_CORE_INIT_EVERSION = -1, /**< hal_ops.version != HAL_VERSION or hal_ops.size too small */
    FW_CORE_INIT_EBADHAL = -2,  /**< a required member is NULL, or a constant is out of range */
};

/** One controller. Treat as opaque: the members are documented in their module headers, together with the rules
 *  for data shared between the interrupts and the main loop. */
struct fw_core {
    const struct hal_ops *hal;   /**< the port, fixed at init */
    struct fw_config cfg;        /**< configuration in effect (main loop) */
    struct store store;          /**< flash slot bookkeeping (main loop) */
    struct link link;            /**< host link: rx ring (shared with the link interrupt), tx ring, codec server */
    struct stepper st;           /**< the step interrupt's job and notices (shared with fw_core_step_isr) */
    struct motion mo;            /**< motion queue and move sequencing (main loop) */
    struct homing ho;            /**< homing sequence (main loop) */
    struct inputs in;            /**< debounced inputs (main loop) */
    struct machine sm;           /**< device state, fault latch, homed axes, host watchdog, aux outputs (main) */
    volatile uint8_t halt_req;   /**< set by fw_core_input_isr (e-stop seen), consumed by fw_core_poll */
    volatile uint8_t safety_req; /**< FW_SAFETY_* bits set by fw_core_safety_request, consumed by fw_core_poll */
    uint8_t status_snap[2][FW_STATUS_PAYLOAD]; /**< STATUS_RSP payloads written by the main loop, alternately */
    volatile uint8_t status_cur; /**< the snapshot readers use (the main loop writes the other, then flips) */
    uint32_t lost_seen;          /**< st.lost already reported (main loop) */
    bool ready;                  /**< fw_core_init succeeded */
};

/** Initialise `core` for the port `ops` (which must outlive it): check the HAL, put outputs in their safe state,
 *  load the configuration from flash (defaults on first boot), enter UNHOMED. Returns enum fw_core_init_result;
 *  on failure the core must not be used (fw_core_poll/isr calls are then no-ops). */
int fw_core_init(struct fw_core *core, const struct hal_ops *ops);

/** Main loop body: handle host requests, notices from the interrupts, inputs, watchdogs; send responses and
 *  events. Returns quickly (bounded work per call); call it continuously. [MAIN] */
void fw_core_poll(struct fw_core *core);

/** The step-timer interrupt handler: the port calls it when the tick armed with hal_ops.timer_arm is reached.
 *  [ISR, highest priority of the core's interrupts, never re-entered] */
void fw_core_step_isr(struct fw_core *core);

/** Bytes received from the host. Returns how many were accepted (the rest must be offered again later; see
 *  hal_ops.link_rx_resume). [ISR (link interrupt, below the step timer) or MAIN; one producer only] */
size_t fw_core_link_rx(struct fw_core *core, const uint8_t *data, size_t n);

/** Free space for fw_core_link_rx, in bytes. [ANY] */
size_t fw_core_link_rx_space(const struct fw_core *core);

/** The link was reset (USB bus reset, SET_CONFIGURATION, socket reconnect): partial frames are discarded at the
 *  next poll. [ISR or MAIN] */
void fw_core_link_reset(struct fw_core *core);

/** An input changed (optional EXTI hook): if the e-stop input is asserted, stepping stops now; the state change
 *  follows in fw_core_poll. [ISR below the step timer, or MAIN] */
void fw_core_input_isr(struct fw_core *core);

/** A STOP or ESTOP request (FCP_MSG_STOP, FCP_MSG_ESTOP) from outside the protocol link: executed at the next
 *  fw_core_poll exactly as the request would be (a STOP that the state does not accept is dropped), announced by
 *  the usual events on the link; it does not answer and does not feed the host watchdog. Returns false for any
 *  other id (the port refuses it, e.g. with a STALL). [ISR below the step timer, or MAIN] */
bool fw_core_safety_request(struct fw_core *core, uint8_t request_id);

/** The status as a STATUS_RSP payload (FW_STATUS_PAYLOAD bytes, little-endian, PROTOCOL.md 4.2) as of the end of
 *  the last fw_core_poll (its time_us says when). Valid until the next fw_core_poll. [ANY] */
const uint8_t *fw_core_status_snapshot(const struct fw_core *core);

/** Current device state (enum fcp_state). [ANY] */
uint8_t fw_core_state(const struct fw_core *core);

/** True when the core has nothing to do until the next interrupt, input change or host byte: no job running, no
 *  pending output, no input being debounced, no homing wait. `next_us` also covers the host watchdog. `next_us` (may be NULL) receives the
 *  device time at which fw_core_poll must run again at the latest (UINT64_MAX: only on an external event).
 *  Lets a simulator skip virtual time; a port may use it to sleep (WFI). [MAIN] */
bool fw_core_idle(const struct fw_core *core, uint64_t *next_us);

/** sizeof(struct fw_core), for memory reports. */
size_t fw_core_sizeof(void);

#ifdef __cplusplus
}
#endif

#endif /* FWCORE_CORE_H */
