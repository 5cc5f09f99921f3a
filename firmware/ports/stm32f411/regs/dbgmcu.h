/* Debug MCU configuration (DBGMCU): freeze the watchdog while a debugger halts the core (RM0383 §23.16). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_DBGMCU_H
#define FC_STM32_REGS_DBGMCU_H

#include <stdint.h>

#define DBGMCU_APB1_FZ               (*(volatile uint32_t *)0xE0042008u)
#define DBGMCU_APB1_FZ_DBG_IWDG_STOP (1u << 12)

#endif
