/* Nested vectored interrupt controller (NVIC) and the STM32F411 interrupt numbers used (RM0383 §10.1.3 table 37). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_NVIC_H
#define FC_STM32_REGS_NVIC_H

#include <stdint.h>

#define NVIC_ISER ((volatile uint32_t *)0xE000E100u) /* set-enable, 8 words */
#define NVIC_ICER ((volatile uint32_t *)0xE000E180u) /* clear-enable */
#define NVIC_ISPR ((volatile uint32_t *)0xE000E200u) /* set-pending */
#define NVIC_ICPR ((volatile uint32_t *)0xE000E280u) /* clear-pending */
#define NVIC_IPR  ((volatile uint8_t *)0xE000E400u)  /* one priority byte per IRQ */

/* The STM32F4 implements 4 priority bits: the upper nibble of each priority byte. */
#define NVIC_PRIO_BITS   4u
#define NVIC_PRIO(level) ((uint8_t)((level) << (8u - NVIC_PRIO_BITS)))

/* Interrupt numbers (position in the vector table after the 16 system entries). */
#define IRQ_FLASH  4
#define IRQ_TIM2   28
#define IRQ_TIM5   50
#define IRQ_OTG_FS 67
#define IRQ_COUNT  86 /* last is SPI5 = 85 */

/* Enables interrupt irq at priority level (0 = most urgent .. 15). */
static inline void nvic_enable(unsigned irq, unsigned level)
{
    NVIC_IPR[irq] = NVIC_PRIO(level);
    NVIC_ICPR[irq >> 5] = 1u << (irq & 31u);
    NVIC_ISER[irq >> 5] = 1u << (irq & 31u);
}

/* Disables interrupt irq (takes effect before the next instruction after the barrier the caller issues). */
static inline void nvic_disable(unsigned irq)
{
    NVIC_ICER[irq >> 5] = 1u << (irq & 31u);
}

#endif
