/* board_io: what the board's pins and mechanics read now — positions, device clock, input levels (a leaf: the HAL
 * and the board's lifetime code both read through it).
 * SPDX-License-Identifier: MIT */
#include "board.h"

void board_positions(const struct board *b, double mm[FCSIM_MAX_AXES])
{
    for (unsigned a = 0; a < FCSIM_MAX_AXES; a++) {
        mm[a] = a < b->cfg.axes ? motor_mm(&b->axis[a]) : 0.0;
    }
}

uint64_t board_device_us(const struct board *b)
{
    return (b->clock.now_ns - b->boot_ns) / 1000u;
}

uint32_t board_pins(const struct board *b)
{
    uint32_t pins = 0;
    uint64_t now = b->clock.now_ns;
    for (unsigned a = 0; a < b->cfg.axes; a++) {
        if (limit_switch_level(&b->sw[a][FCSIM_END_MIN], now)) {
            pins |= HAL_IN_LIMIT_MIN(a);
        }
        if (limit_switch_level(&b->sw[a][FCSIM_END_MAX], now)) {
            pins |= HAL_IN_LIMIT_MAX(a);
        }
    }
    /* Fixed polarities of hal.h: e-stop, interlock, aux and driver fault are active LOW, power good is HIGH. */
    if (!(b->inputs & (1u << FCSIM_IN_ESTOP_PRESSED))) {
        pins |= HAL_IN_ESTOP;
    }
    if (!(b->inputs & (1u << FCSIM_IN_INTERLOCK_CLOSED))) {
        pins |= HAL_IN_INTERLOCK;
    }
    if (!(b->inputs & (1u << FCSIM_IN_AUX0))) {
        pins |= HAL_IN_AUX(0);
    }
    if (!(b->inputs & (1u << FCSIM_IN_AUX1))) {
        pins |= HAL_IN_AUX(1);
    }
    if (!(b->inputs & (1u << FCSIM_IN_DRIVER_FAULT))) {
        pins |= HAL_IN_DRIVER_FAULT;
    }
    if (b->inputs & (1u << FCSIM_IN_POWER_GOOD)) {
        pins |= HAL_IN_POWER_GOOD;
    }
    return pins;
}
