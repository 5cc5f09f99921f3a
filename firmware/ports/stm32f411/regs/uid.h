/* Device electronic signature: 96-bit unique ID and flash size (RM0383 §24.1, §24.2). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_UID_H
#define FC_STM32_REGS_UID_H

#include <stdint.h>

/* Three 32-bit words at 0x1FFF7A10, 0x1FFF7A14, 0x1FFF7A18 (read-only, factory programmed). */
#define UID_BASE       ((const volatile uint32_t *)0x1FFF7A10u)
/* Flash size in KiB, 16 bits at 0x1FFF7A22. */
#define FLASH_SIZE_KIB (*(const volatile uint16_t *)0x1FFF7A22u)

#endif
