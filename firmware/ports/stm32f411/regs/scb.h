/* Cortex-M4 system control block (SCB) and coprocessor access (ARMv7-M ARM §B3.2; PM0214 §4.4). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_SCB_H
#define FC_STM32_REGS_SCB_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t CPUID;   /* 0x00 */
    volatile uint32_t ICSR;    /* 0x04 */
    volatile uint32_t VTOR;    /* 0x08 vector table offset */
    volatile uint32_t AIRCR;   /* 0x0C application interrupt and reset control */
    volatile uint32_t SCR;     /* 0x10 */
    volatile uint32_t CCR;     /* 0x14 configuration and control */
    volatile uint8_t SHPR[12]; /* 0x18 system handler priorities, handlers 4..15 */
    volatile uint32_t SHCSR;   /* 0x24 */
    volatile uint32_t CFSR;    /* 0x28 configurable fault status */
    volatile uint32_t HFSR;    /* 0x2C */
    volatile uint32_t DFSR;    /* 0x30 */
    volatile uint32_t MMFAR;   /* 0x34 */
    volatile uint32_t BFAR;    /* 0x38 */
} scb_regs_t;

_Static_assert(offsetof(scb_regs_t, AIRCR) == 0x0C, "SCB_AIRCR offset");
_Static_assert(offsetof(scb_regs_t, BFAR) == 0x38, "SCB_BFAR offset");

#define SCB       ((scb_regs_t *)0xE000ED00u)
#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

#define SCB_AIRCR_VECTKEY       (0x05FAu << 16)
#define SCB_AIRCR_PRIGROUP_MASK (7u << 8)
#define SCB_AIRCR_SYSRESETREQ   (1u << 2)
#define SCB_CCR_DIV_0_TRP       (1u << 4)
#define SCB_SHCSR_MEMFAULTENA   (1u << 16)
#define SCB_SHCSR_BUSFAULTENA   (1u << 17)
#define SCB_SHCSR_USGFAULTENA   (1u << 18)
/* CP10 and CP11 (the FPU) full access. */
#define SCB_CPACR_FPU_FULL      (0xFu << 20)

/* System handler indices into SHPR: handler number minus 4. */
#define SCB_SHPR_SVCALL  (11 - 4)
#define SCB_SHPR_PENDSV  (14 - 4)
#define SCB_SHPR_SYSTICK (15 - 4)

#endif
