/* config.h — the configuration in effect (RAM): device keys of config.def and per-axis CONFIGURE_AXIS settings.
 * SPDX-License-Identifier: MIT
 *
 * Main loop only. The layout of keys, ranges and defaults is the protocol's (fcproto/config.def and the
 * CONFIGURE_AXIS row of messages.def); this module adds the device-specific limits that the protocol leaves to the
 * firmware: speeds must be reachable with the step timer (profile.h limits), at most FW_MAX_STEP_RATE steps/s per
 * axis, and every position of the axis in steps must fit in 31 bits.
 */
#ifndef FWCORE_CONFIG_H
#define FWCORE_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/messages.h"
#include "hal.h"

/** Highest step rate per axis the core plans (steps/s); CONFIGURE_AXIS refuses faster speeds (BAD_VALUE, detail =
 *  the highest allowed um/s). */
#define FW_MAX_STEP_RATE      50000u
/** Highest sum of the step rates of the axes of one move (steps/s); the straight-line planner slows a move down
 *  to stay below it. bench/firmware measures the step interrupt at about 300 Cortex-M4 instructions per call
 *  (one step each when the axes' steps do not coincide, the worst case): 100 kHz is then about half of a 96 MHz
 *  core at 1.5 cycles per instruction (bench/firmware/README.md). */
#define FW_MAX_AGGREGATE_RATE 100000u

/** Index of each device key of config.def in fw_config.dev[]: FW_DK_<NAME>. */
enum fw_dev_key {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) FW_DK_##NAME,
#include "fcproto/config.def"
#undef FCP_CFG
    FW_DK_COUNT
};

/** Number of CONFIGURE_AXIS fields that are configuration keys (fields 1..12; field 0 is the axis index). */
#define FW_AXIS_KEYS 12u

/** The configuration in effect. */
struct fw_config {
    uint8_t configured;                          /**< bit a: axis a has a complete configuration */
    fcp_configure_axis_msg_t axis[HAL_MAX_AXES]; /**< CONFIGURE_AXIS fields of each axis (member `axis` = a) */
    int32_t dev[FW_DK_COUNT];                    /**< device keys, config.def order */
};

/** Defaults of a first boot: device keys at their config.def defaults, no axis configured. */
void config_defaults(struct fw_config *cfg);

/** Check an axis configuration against the device limits (the codec has checked ranges and cross-field rules).
 *  On failure returns BAD_VALUE and fills diag (field index of CONFIGURE_AXIS, violated limit). */
fcp_err_t config_check_axis(const struct hal_ops *hal, const fcp_configure_axis_msg_t *m, fcp_diag_t *diag);

/** Value of configuration key `key`: OK or UNKNOWN_KEY. Keys of an axis that is not configured read the value
 *  written so far (0 until written). */
fcp_err_t config_get(const struct fw_config *cfg, uint16_t key, int32_t *value);

/** Set key `key` to `value` after the checks (key range; for a configured axis also the cross-field rules and
 *  the device limits, so it stays valid). A key of an unconfigured axis is stored, and the axis becomes configured
 *  once its keys form a valid configuration. Errors: UNKNOWN_KEY (diag.detail = key), BAD_VALUE (diag.field = 1,
 *  the value field of CONFIG_WRITE; diag.detail = violated limit). *axis_changed = the axis whose (complete)
 *  configuration changed, or -1. */
fcp_err_t config_set(struct fw_config *cfg, const struct hal_ops *hal, uint16_t key, int32_t value, int *axis_changed,
                     fcp_diag_t *diag);

/** CONFIGURE_AXIS field `field` (enum config_axis_field) of m. */
int64_t config_axis_field(const fcp_configure_axis_msg_t *m, unsigned field);
/** Set field `field` (1..12) of m to v (already checked against the field's range). */
void config_axis_set_field(fcp_configure_axis_msg_t *m, unsigned field, int32_t v);
/** The codec's range and cross-field checks, then config_check_axis. */
fcp_err_t config_validate_axis(const struct hal_ops *hal, const fcp_configure_axis_msg_t *m, fcp_diag_t *diag);

/** Convert micrometres to steps of axis `a` (rounded to nearest, ties away from zero). */
int32_t config_um_to_steps(const struct fw_config *cfg, unsigned a, int32_t um);
/** Convert steps of axis `a` to micrometres (rounded to nearest). */
int32_t config_steps_to_um(const struct fw_config *cfg, unsigned a, int32_t steps);
/** Cruise period P and K of axis `a` for speed v_um_s and acceleration a_um_s2 (profile_params). */
int config_profile_params(const struct fw_config *cfg, const struct hal_ops *hal, unsigned a, uint32_t v_um_s,
                          uint32_t a_um_s2, uint32_t *period, uint64_t *k);

#endif /* FWCORE_CONFIG_H */
