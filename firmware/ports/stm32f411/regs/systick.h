/* Cortex-M SysTick timer register map (ARMv7-M ARM §B3.3; PM0214 §4.5). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_SYSTICK_H
#define FC_STM32_REGS_SYSTICK_H

#include <stdint.h>

typedef struct {
    volatile uint32_t CTRL;  /* 0x00 */
    volatile uint32_t LOAD;  /* 0x04 24-bit reload */
    volatile uint32_t VAL;   /* 0x08 current value (counts down) */
    volatile uint32_t CALIB; /* 0x0C */
} systick_regs_t;

#define SYSTICK ((systick_regs_t *)0xE000E010u)

#define SYSTICK_CTRL_ENABLE    (1u << 0)
#define SYSTICK_CTRL_TICKINT   (1u << 1)
#define SYSTICK_CTRL_CLKSOURCE (1u << 2) /* 1 = processor clock */
#define SYSTICK_CTRL_COUNTFLAG (1u << 16)

#endif
