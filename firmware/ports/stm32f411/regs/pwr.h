/* Power controller (PWR) register map: regulator voltage scaling (RM0383 §5.4). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_PWR_H
#define FC_STM32_REGS_PWR_H

#include <stdint.h>

typedef struct {
    volatile uint32_t CR;  /* 0x00 (§5.4.1) */
    volatile uint32_t CSR; /* 0x04 (§5.4.2) */
} pwr_regs_t;

#define PWR ((pwr_regs_t *)0x40007000u)

/* VOS[15:14] = 11: scale 1, needed for HCLK above 84 MHz (up to 100 MHz). */
#define PWR_CR_VOS_MASK   (3u << 14)
#define PWR_CR_VOS_SCALE1 (3u << 14)
#define PWR_CSR_VOSRDY    (1u << 14)

#endif
