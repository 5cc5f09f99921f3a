/* Independent watchdog (IWDG) register map and keys (RM0383 §15.4), clocked by the ~32 kHz LSI. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_IWDG_H
#define FC_STM32_REGS_IWDG_H

#include <stdint.h>

typedef struct {
    volatile uint32_t KR;  /* 0x00 key (§15.4.1) */
    volatile uint32_t PR;  /* 0x04 prescaler: 0 = /4 .. 6 = /256 (§15.4.2) */
    volatile uint32_t RLR; /* 0x08 12-bit reload (§15.4.3) */
    volatile uint32_t SR;  /* 0x0C update-in-progress flags (§15.4.4) */
} iwdg_regs_t;

#define IWDG ((iwdg_regs_t *)0x40003000u)

#define IWDG_KEY_START  0xCCCCu
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_SR_PVU     (1u << 0)
#define IWDG_SR_RVU     (1u << 1)
#define IWDG_RLR_MAX    0x0FFFu

#endif
