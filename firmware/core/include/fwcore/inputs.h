/* inputs.h — input levels to meanings (asserted = pressed / open / fault), debouncing, and which inputs are limits
 * and which halt stepping.
 * SPDX-License-Identifier: MIT
 *
 * "Asserted" per input: limit switch pressed (polarity from config LIMIT_ACTIVE_LOW), e-stop pressed, interlock
 * OPEN, aux input active, driver fault, motor power LOST (fixed polarities of hal.h). Absent inputs are never
 * asserted. A bit's debounced value follows its raw value once that has been stable for INPUTS_DEBOUNCE_US.
 * What the main loop does about them is the machine's (machine_poll_inputs, machine.h); this module calls
 * nothing above it. Main loop only; the polarity is also copied to stepper.in_xor (one aligned word, read by the
 * interrupt), changed only by CONFIG_WRITE of LIMIT_ACTIVE_LOW.
 */
#ifndef FWCORE_INPUTS_H
#define FWCORE_INPUTS_H

#include <stdbool.h>
#include <stdint.h>

#define INPUTS_DEBOUNCE_US 2000u /**< stable time before a level change counts (= HOMING_DEBOUNCE_US) */
#define INPUTS_BITS        14u   /**< HAL_IN_* bits in use */

/** Input state (main loop only). */
struct inputs {
    uint32_t raw;                     /**< asserted bits at the last sample */
    uint32_t debounced;               /**< debounced asserted bits */
    uint64_t changed_us[INPUTS_BITS]; /**< time each raw bit last changed */
};

struct fw_core;

/** First sample (debounced = raw) and polarity from the configuration. */
void inputs_init(struct fw_core *c);
/** Recompute the level->asserted polarity after LIMIT_ACTIVE_LOW changed. */
void inputs_update_polarity(struct fw_core *c);
/** Sample and debounce. Returns the device time of the sample. */
uint64_t inputs_poll(struct fw_core *c);
/** Asserted bits now (raw, undebounced, from the last sample). */
uint32_t inputs_asserted(const struct fw_core *c);
/** Debounced asserted bits. */
uint32_t inputs_debounced(const struct fw_core *c);
/** True if every bit of `mask` has kept its raw value for at least `us`. */
bool inputs_stable(const struct fw_core *c, uint32_t mask, uint32_t us);
/** Sample the inputs now (raw asserted bits, does not update the debouncer). [ANY] */
uint32_t inputs_sample(const struct fw_core *c);
/** Mask of fitted limit-switch inputs (present, on configured axes with LIMITS_FITTED). */
uint32_t inputs_limit_mask(const struct fw_core *c);
/** Inputs that halt stepping at once during any motion: fitted limits, e-stop, driver fault, power loss. */
uint32_t inputs_halt_mask(const struct fw_core *c);

#endif /* FWCORE_INPUTS_H */
