/* config.c — configuration keys: defaults, get/set through the protocol's tables, device-specific limits, units.
 * SPDX-License-Identifier: MIT */
#include "fwcore/config.h"

#include <string.h>

#include "fwcore/config_fields.h"
#include "fwcore/profile.h"

void config_defaults(struct fw_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    static const int32_t defs[FW_DK_COUNT] = {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) (def),
#include "fcproto/config.def"
#undef FCP_CFG
    };
    memcpy(cfg->dev, defs, sizeof defs);
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        cfg->axis[a].axis = (uint8_t)a;
    }
}

/* Index in dev[] of a device key, or -1. */
static int dev_index(uint16_t key)
{
    static const uint16_t keys[FW_DK_COUNT] = {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) (key),
#include "fcproto/config.def"
#undef FCP_CFG
    };
    for (int i = 0; i < (int)FW_DK_COUNT; i++) {
        if (keys[i] == key) {
            return i;
        }
    }
    return -1;
}

/* Split an axis key into axis and CONFIGURE_AXIS field; false if `key` is not one. */
static bool axis_key(uint16_t key, unsigned *axis, unsigned *field)
{
    if (key < 0x1000u) {
        return false;
    }
    *axis = ((unsigned)key - 0x1000u) >> 8;
    *field = key & 0xFFu;
    return *axis < HAL_MAX_AXES && *field >= 1u && *field <= FW_AXIS_KEYS && key == FCP_CFG_AXIS(*axis, *field);
}

/* um * (steps/mm * 1000) / UM_STEPS_DEN = steps (1 mm = 1000 um, and the factor 1000 of steps_per_mm_milli). */
#define UM_STEPS_DEN 1000000u

static fcp_err_t bad(fcp_diag_t *diag, uint8_t field, int64_t detail)
{
    diag->field = field;
    diag->detail = detail > INT32_MAX ? INT32_MAX : (detail < INT32_MIN ? INT32_MIN : (int32_t)detail);
    return FCP_ERR_BAD_VALUE;
}

int config_profile_params(const struct fw_config *cfg, const struct hal_ops *hal, unsigned a, uint32_t v_um_s,
                          uint32_t a_um_s2, uint32_t *period, uint64_t *k)
{
    uint64_t spm = cfg->axis[a].steps_per_mm_milli;
    return profile_params(hal->step_timer_hz, (uint64_t)v_um_s * spm, UM_STEPS_DEN, (uint64_t)a_um_s2 * spm,
                          UM_STEPS_DEN, period, k);
}

/* Check one speed field of m: reachable by the timer, not above FW_MAX_STEP_RATE, accel sufficient. */
static fcp_err_t check_speed(const struct hal_ops *hal, const fcp_configure_axis_msg_t *m, uint8_t field,
                             uint32_t v_um_s, fcp_diag_t *diag)
{
    uint64_t spm = m->steps_per_mm_milli, f = hal->step_timer_hz;
    uint64_t v_max = (uint64_t)FW_MAX_STEP_RATE * UM_STEPS_DEN / spm;
    if (v_um_s > v_max) {
        return bad(diag, field, (int64_t)v_max);
    }
    uint32_t period;
    uint64_t k;
    int r = profile_params(hal->step_timer_hz, (uint64_t)v_um_s * spm, UM_STEPS_DEN, (uint64_t)m->max_accel_um_s2 * spm,
                           UM_STEPS_DEN, &period, &k);
    if (r == PROFILE_ESLOW) {
        return bad(diag, field, (int64_t)((f * UM_STEPS_DEN) / ((uint64_t)PROFILE_MAX_PERIOD * spm) + 1u));
    }
    if (r != PROFILE_OK) {
        /* T_a = f v / a (spm cancels) < 2^31 ticks and K = 2 f^2 1e6 / (a spm) <= 2^60. */
        uint64_t a_ta = f * v_um_s / PROFILE_MAX_TA + 1u;
        uint64_t a_k = (2u * f * f / spm) / (PROFILE_MAX_K / UM_STEPS_DEN) + 1u;
        return bad(diag, CA_MAX_ACCEL, (int64_t)(a_ta > a_k ? a_ta : a_k));
    }
    return FCP_ERR_OK;
}

fcp_err_t config_check_axis(const struct hal_ops *hal, const fcp_configure_axis_msg_t *m, fcp_diag_t *diag)
{
    if (m->axis >= hal->axis_count) {
        return bad(diag, CA_AXIS, hal->axis_count - 1);
    }
    fcp_err_t e = check_speed(hal, m, CA_MAX_VELOCITY, m->max_velocity_um_s, diag);
    if (e == FCP_ERR_OK) {
        e = check_speed(hal, m, CA_HOME_FAST, m->home_fast_um_s, diag);
    }
    if (e == FCP_ERR_OK) {
        e = check_speed(hal, m, CA_HOME_SLOW, m->home_slow_um_s, diag);
    }
    if (e == FCP_ERR_OK && (m->flags & FCP_AXIS_FLAG_LIMITS_FITTED)) {
        uint32_t home_bit =
            (m->flags & FCP_AXIS_FLAG_HOME_TO_MAX) ? HAL_IN_LIMIT_MAX(m->axis) : HAL_IN_LIMIT_MIN(m->axis);
        if ((hal->inputs_present & home_bit) == 0) {
            return bad(diag, CA_FLAGS, m->flags & ~FCP_AXIS_FLAG_LIMITS_FITTED);
        }
    }
    return e;
}

int64_t config_axis_field(const fcp_configure_axis_msg_t *m, unsigned field)
{
    switch (field) {
    case CA_AXIS:
        return m->axis;
    case CA_FLAGS:
        return m->flags;
    case CA_STEPS_PER_MM:
        return m->steps_per_mm_milli;
    case CA_TRAVEL_MIN:
        return m->travel_min_um;
    case CA_TRAVEL_MAX:
        return m->travel_max_um;
    case CA_MAX_VELOCITY:
        return m->max_velocity_um_s;
    case CA_MAX_ACCEL:
        return m->max_accel_um_s2;
    case CA_HOME_FAST:
        return m->home_fast_um_s;
    case CA_HOME_SLOW:
        return m->home_slow_um_s;
    case CA_HOME_BACKOFF:
        return m->home_backoff_um;
    case CA_HOME_POSITION:
        return m->home_position_um;
    case CA_BACKLASH:
        return m->backlash_um;
    case CA_SETTLE:
        return m->settle_us;
    default:
        return 0;
    }
}

void config_axis_set_field(fcp_configure_axis_msg_t *m, unsigned field, int32_t v)
{
    /* The caller has checked v against the field's range (fcp_cfg_lookup), so the casts are exact. */
    switch (field) {
    case CA_FLAGS:
        m->flags = (uint8_t)v;
        break;
    case CA_STEPS_PER_MM:
        m->steps_per_mm_milli = (uint32_t)v;
        break;
    case CA_TRAVEL_MIN:
        m->travel_min_um = v;
        break;
    case CA_TRAVEL_MAX:
        m->travel_max_um = v;
        break;
    case CA_MAX_VELOCITY:
        m->max_velocity_um_s = (uint32_t)v;
        break;
    case CA_MAX_ACCEL:
        m->max_accel_um_s2 = (uint32_t)v;
        break;
    case CA_HOME_FAST:
        m->home_fast_um_s = (uint32_t)v;
        break;
    case CA_HOME_SLOW:
        m->home_slow_um_s = (uint32_t)v;
        break;
    case CA_HOME_BACKOFF:
        m->home_backoff_um = (uint32_t)v;
        break;
    case CA_HOME_POSITION:
        m->home_position_um = v;
        break;
    case CA_BACKLASH:
        m->backlash_um = (uint32_t)v;
        break;
    case CA_SETTLE:
        m->settle_us = (uint32_t)v;
        break;
    default:
        break;
    }
}

fcp_err_t config_validate_axis(const struct hal_ops *hal, const fcp_configure_axis_msg_t *m, fcp_diag_t *diag)
{
    fcp_msg_t msg;
    fcp_msg_init(&msg, FCP_MSG_CONFIGURE_AXIS, 0);
    msg.u.configure_axis = *m;
    fcp_err_t e = fcp_msg_check(&msg, diag);
    return e != FCP_ERR_OK ? e : config_check_axis(hal, m, diag);
}

fcp_err_t config_get(const struct fw_config *cfg, uint16_t key, int32_t *value)
{
    int i = dev_index(key);
    if (i >= 0) {
        *value = cfg->dev[i];
        return FCP_ERR_OK;
    }
    unsigned a, field;
    if (!axis_key(key, &a, &field)) {
        return FCP_ERR_UNKNOWN_KEY;
    }
    *value = (int32_t)config_axis_field(&cfg->axis[a], field); /* 0 until written (PROTOCOL.md 6.4) */
    return FCP_ERR_OK;
}

fcp_err_t config_set(struct fw_config *cfg, const struct hal_ops *hal, uint16_t key, int32_t value, int *axis_changed,
                     fcp_diag_t *diag)
{
    fcp_cfg_info_t info;
    unsigned a = 0, field = 0; /* set by axis_key() whenever they are read; zeroed for -O2's flow analysis */
    int i = dev_index(key);
    *axis_changed = -1;
    diag->field = 0; /* UNKNOWN_KEY: field key, detail the key */
    diag->detail = key;
    if (!fcp_cfg_lookup(key, &info) || (i < 0 && !axis_key(key, &a, &field))) {
        return FCP_ERR_UNKNOWN_KEY;
    }
    if (value < info.min) {
        return bad(diag, 1, info.min);
    }
    if (value > info.max) {
        return bad(diag, 1, info.max);
    }
    if (i >= 0) {
        cfg->dev[i] = value;
        return FCP_ERR_OK;
    }
    /* Axis key: a configured axis must stay valid; an unconfigured one collects its keys and becomes configured
     * as soon as they form a valid configuration (writing the twelve keys equals CONFIGURE_AXIS). */
    fcp_configure_axis_msg_t staged = cfg->axis[a];
    staged.axis = (uint8_t)a;
    config_axis_set_field(&staged, field, value);
    fcp_diag_t d = {FCP_NONE_U8, 0};
    bool valid = config_validate_axis(hal, &staged, &d) == FCP_ERR_OK;
    bool configured = (cfg->configured & (1u << a)) != 0;
    if (configured && !valid) {
        return bad(diag, 1, d.detail);
    }
    cfg->axis[a] = staged;
    if (valid) {
        cfg->configured |= (uint8_t)(1u << a);
        *axis_changed = (int)a;
    }
    return FCP_ERR_OK;
}

int32_t config_um_to_steps(const struct fw_config *cfg, unsigned a, int32_t um)
{
    int64_t p = (int64_t)um * (int64_t)cfg->axis[a].steps_per_mm_milli; /* steps * 1e6 */
    int64_t q = (p >= 0 ? p + 500000 : p - 500000) / 1000000;
    return (int32_t)q;
}

int32_t config_steps_to_um(const struct fw_config *cfg, unsigned a, int32_t steps)
{
    int64_t spm = cfg->axis[a].steps_per_mm_milli;
    if (spm == 0) {
        return 0;
    }
    int64_t p = (int64_t)steps * 1000000;
    int64_t q = (p >= 0 ? p + spm / 2 : p - spm / 2) / spm;
    return q > INT32_MAX ? INT32_MAX : (q < INT32_MIN ? INT32_MIN : (int32_t)q);
}
