/* Reset and clock control (RCC) register map and the bits the port uses (RM0383 §6.3). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_RCC_H
#define FC_STM32_REGS_RCC_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t CR;       /* 0x00 clock control (§6.3.1) */
    volatile uint32_t PLLCFGR;  /* 0x04 PLL configuration (§6.3.2) */
    volatile uint32_t CFGR;     /* 0x08 clock configuration (§6.3.3) */
    volatile uint32_t CIR;      /* 0x0C clock interrupt */
    volatile uint32_t AHB1RSTR; /* 0x10 */
    volatile uint32_t AHB2RSTR; /* 0x14 */
    uint32_t reserved0[2];
    volatile uint32_t APB1RSTR; /* 0x20 */
    volatile uint32_t APB2RSTR; /* 0x24 */
    uint32_t reserved1[2];
    volatile uint32_t AHB1ENR; /* 0x30 (§6.3.9) */
    volatile uint32_t AHB2ENR; /* 0x34 (§6.3.10) */
    uint32_t reserved2[2];
    volatile uint32_t APB1ENR; /* 0x40 (§6.3.11) */
    volatile uint32_t APB2ENR; /* 0x44 (§6.3.12) */
    uint32_t reserved3[2];
    volatile uint32_t AHB1LPENR; /* 0x50 */
    volatile uint32_t AHB2LPENR; /* 0x54 */
    uint32_t reserved4[2];
    volatile uint32_t APB1LPENR; /* 0x60 */
    volatile uint32_t APB2LPENR; /* 0x64 */
    uint32_t reserved5[2];
    volatile uint32_t BDCR; /* 0x70 */
    volatile uint32_t CSR;  /* 0x74 control/status, reset flags (§6.3.18) */
    uint32_t reserved6[2];
    volatile uint32_t SSCGR;      /* 0x80 */
    volatile uint32_t PLLI2SCFGR; /* 0x84 */
    uint32_t reserved7;
    volatile uint32_t DCKCFGR; /* 0x8C */
} rcc_regs_t;

_Static_assert(offsetof(rcc_regs_t, AHB1ENR) == 0x30, "RCC_AHB1ENR offset");
_Static_assert(offsetof(rcc_regs_t, APB2ENR) == 0x44, "RCC_APB2ENR offset");
_Static_assert(offsetof(rcc_regs_t, CSR) == 0x74, "RCC_CSR offset");
_Static_assert(offsetof(rcc_regs_t, DCKCFGR) == 0x8C, "RCC_DCKCFGR offset");

#define RCC ((rcc_regs_t *)0x40023800u)

#define RCC_CR_HSION  (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON  (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_HSEBYP (1u << 18)
#define RCC_CR_PLLON  (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)

#define RCC_PLLCFGR_PLLM(m)    ((uint32_t)(m) << 0)                /* 2..63 */
#define RCC_PLLCFGR_PLLN(n)    ((uint32_t)(n) << 6)                /* 50..432 */
#define RCC_PLLCFGR_PLLP(p)    ((((uint32_t)(p) / 2u) - 1u) << 16) /* p = 2, 4, 6, 8 */
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ(q)    ((uint32_t)(q) << 24) /* 2..15 */

#define RCC_CFGR_SW_MASK    (3u << 0)
#define RCC_CFGR_SW_PLL     (2u << 0)
#define RCC_CFGR_SWS_MASK   (3u << 2)
#define RCC_CFGR_SWS_PLL    (2u << 2)
#define RCC_CFGR_HPRE_DIV1  (0u << 4)
#define RCC_CFGR_PPRE1_DIV2 (4u << 10)
#define RCC_CFGR_PPRE2_DIV1 (0u << 13)

#define RCC_AHB1ENR_GPIOAEN   (1u << 0)
#define RCC_AHB1ENR_GPIOBEN   (1u << 1)
#define RCC_AHB1ENR_GPIOCEN   (1u << 2)
#define RCC_AHB2ENR_OTGFSEN   (1u << 7)
#define RCC_AHB2RSTR_OTGFSRST (1u << 7)
#define RCC_APB1ENR_TIM2EN    (1u << 0)
#define RCC_APB1ENR_TIM5EN    (1u << 3)
#define RCC_APB1ENR_PWREN     (1u << 28)
#define RCC_APB2ENR_SYSCFGEN  (1u << 14)

#define RCC_CSR_LSION    (1u << 0)
#define RCC_CSR_LSIRDY   (1u << 1)
#define RCC_CSR_RMVF     (1u << 24)
#define RCC_CSR_BORRSTF  (1u << 25)
#define RCC_CSR_PINRSTF  (1u << 26)
#define RCC_CSR_PORRSTF  (1u << 27)
#define RCC_CSR_SFTRSTF  (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)
#define RCC_CSR_LPWRRSTF (1u << 31)

#endif
