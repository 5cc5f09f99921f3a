/* inputs.c — input polarity, debouncing and the masks of the limit and halt inputs (a leaf: the reactions to
 * e-stop, interlock, driver, power and limits are the machine's, machine_poll_inputs).
 * SPDX-License-Identifier: MIT */
#include "fwcore/inputs.h"

#include "fwcore/core.h"

/* Pins that are asserted when LOW whatever the configuration (hal.h): e-stop, aux inputs, driver fault, power. */
#define FIXED_ACTIVE_LOW (HAL_IN_ESTOP | HAL_IN_AUX(0) | HAL_IN_AUX(1) | HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD)

void inputs_update_polarity(struct fw_core *c)
{
    uint32_t xor = FIXED_ACTIVE_LOW | ((uint32_t)c->cfg.dev[FW_DK_LIMIT_ACTIVE_LOW] & HAL_IN_LIMITS_ALL);
    c->st.in_xor = xor;
    c->st.in_present = c->hal->inputs_present;
}

uint32_t inputs_sample(const struct fw_core *c)
{
    return (c->hal->read_inputs(c->hal->ctx) ^ c->st.in_xor) & c->st.in_present;
}

void inputs_init(struct fw_core *c)
{
    struct inputs *in = &c->in;
    inputs_update_polarity(c);
    in->raw = inputs_sample(c);
    in->debounced = in->raw;
    uint64_t now = c->hal->clock_us(c->hal->ctx);
    for (unsigned b = 0; b < INPUTS_BITS; b++) {
        in->changed_us[b] = now;
    }
}

uint32_t inputs_asserted(const struct fw_core *c)
{
    return c->in.raw;
}

uint32_t inputs_debounced(const struct fw_core *c)
{
    return c->in.debounced;
}

bool inputs_stable(const struct fw_core *c, uint32_t mask, uint32_t us)
{
    uint64_t now = c->hal->clock_us(c->hal->ctx);
    for (unsigned b = 0; b < INPUTS_BITS; b++) {
        if ((mask & (1u << b)) && now - c->in.changed_us[b] < us) {
            return false;
        }
    }
    return true;
}

uint32_t inputs_limit_mask(const struct fw_core *c)
{
    uint32_t m = 0;
    for (unsigned a = 0; a < c->hal->axis_count; a++) {
        if ((c->cfg.configured & (1u << a)) && (c->cfg.axis[a].flags & FCP_AXIS_FLAG_LIMITS_FITTED)) {
            m |= HAL_IN_LIMIT_MIN(a) | HAL_IN_LIMIT_MAX(a);
        }
    }
    return m & c->hal->inputs_present;
}

uint32_t inputs_halt_mask(const struct fw_core *c)
{
    return (inputs_limit_mask(c) | HAL_IN_ESTOP | HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD) & c->hal->inputs_present;
}

uint64_t inputs_poll(struct fw_core *c)
{
    struct inputs *in = &c->in;
    uint64_t now = c->hal->clock_us(c->hal->ctx);
    uint32_t raw = inputs_sample(c), changed = raw ^ in->raw;
    for (unsigned b = 0; b < INPUTS_BITS; b++) {
        uint32_t bit = 1u << b;
        if (changed & bit) {
            in->changed_us[b] = now;
        }
        if (((raw ^ in->debounced) & bit) && now - in->changed_us[b] >= INPUTS_DEBOUNCE_US) {
            in->debounced ^= bit;
        }
    }
    in->raw = raw;
    return now;
}
