/* The USB stack's main-loop critical section on the STM32: masks only the OTG_FS interrupt, so the step timer
   keeps its timing while the main loop touches the bulk queues. */
/* SPDX-License-Identifier: MIT */
#include "../regs/nvic.h"
#include "dcd_otgfs.h"

uint32_t dcd_otgfs_lock(void *ctx)
{
    (void)ctx;
    uint32_t bit = 1u << (IRQ_OTG_FS & 31u);
    uint32_t was = NVIC_ISER[IRQ_OTG_FS >> 5] & bit;
    NVIC_ICER[IRQ_OTG_FS >> 5] = bit;
    /* The disable must take effect before the caller's next access (ARMv7-M ARM §B3.4.1). */
    __asm volatile("dsb\n\tisb" ::: "memory");
    return was;
}

void dcd_otgfs_unlock(void *ctx, uint32_t state)
{
    (void)ctx;
    if (state != 0u) {
        NVIC_ISER[IRQ_OTG_FS >> 5] = state;
    }
}
