/* General-purpose timers TIM2..TIM5 register map (RM0383 §13.4); TIM2 and TIM5 are 32-bit. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_TIM_H
#define FC_STM32_REGS_TIM_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t CR1;   /* 0x00 (§13.4.1) */
    volatile uint32_t CR2;   /* 0x04 */
    volatile uint32_t SMCR;  /* 0x08 */
    volatile uint32_t DIER;  /* 0x0C interrupt enable (§13.4.4) */
    volatile uint32_t SR;    /* 0x10 status; write 0 to clear a flag (§13.4.5) */
    volatile uint32_t EGR;   /* 0x14 event generation */
    volatile uint32_t CCMR1; /* 0x18 */
    volatile uint32_t CCMR2; /* 0x1C */
    volatile uint32_t CCER;  /* 0x20 */
    volatile uint32_t CNT;   /* 0x24 counter */
    volatile uint32_t PSC;   /* 0x28 prescaler: f_cnt = f_tim / (PSC + 1) */
    volatile uint32_t ARR;   /* 0x2C auto-reload */
    uint32_t reserved0;
    volatile uint32_t CCR1; /* 0x34 */
    volatile uint32_t CCR2; /* 0x38 */
    volatile uint32_t CCR3; /* 0x3C */
    volatile uint32_t CCR4; /* 0x40 */
    uint32_t reserved1;
    volatile uint32_t DCR;  /* 0x48 */
    volatile uint32_t DMAR; /* 0x4C */
    volatile uint32_t OR;   /* 0x50 */
} tim_regs_t;

_Static_assert(offsetof(tim_regs_t, CNT) == 0x24, "TIMx_CNT offset");
_Static_assert(offsetof(tim_regs_t, CCR1) == 0x34, "TIMx_CCR1 offset");
_Static_assert(offsetof(tim_regs_t, OR) == 0x50, "TIMx_OR offset");

#define TIM2 ((tim_regs_t *)0x40000000u)
#define TIM5 ((tim_regs_t *)0x40000C00u)

#define TIM_CR1_CEN  (1u << 0)
#define TIM_CR1_UDIS (1u << 1)
#define TIM_CR1_URS  (1u << 2) /* only counter overflow raises UIF, not UG */
#define TIM_CR1_OPM  (1u << 3)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_DIER_UIE (1u << 0)
#define TIM_SR_UIF   (1u << 0)
#define TIM_EGR_UG   (1u << 0)

#endif
