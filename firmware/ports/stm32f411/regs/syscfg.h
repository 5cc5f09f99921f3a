/* System configuration controller (SYSCFG) register map: memory remap (RM0383 §7.2). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_SYSCFG_H
#define FC_STM32_REGS_SYSCFG_H

#include <stdint.h>

typedef struct {
    volatile uint32_t MEMRMP;    /* 0x00 memory remap (§7.2.1) */
    volatile uint32_t PMC;       /* 0x04 */
    volatile uint32_t EXTICR[4]; /* 0x08..0x14 */
    uint32_t reserved[2];
    volatile uint32_t CMPCR; /* 0x20 */
} syscfg_regs_t;

#define SYSCFG ((syscfg_regs_t *)0x40013800u)

/* MEM_MODE[1:0] = 01: system flash memory (the ROM bootloader) mapped at 0x00000000. */
#define SYSCFG_MEMRMP_MEM_MODE_MASK   (3u << 0)
#define SYSCFG_MEMRMP_MEM_MODE_SYSTEM (1u << 0)

#endif
