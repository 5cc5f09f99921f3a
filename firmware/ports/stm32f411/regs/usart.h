/* USART register map (RM0383 §19.6) and the bits the QEMU UART link uses. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_USART_H
#define FC_STM32_REGS_USART_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t SR;   /* 0x00 status (§19.6.1) */
    volatile uint32_t DR;   /* 0x04 data */
    volatile uint32_t BRR;  /* 0x08 baud rate: f_pclk / baud with oversampling 16 */
    volatile uint32_t CR1;  /* 0x0C */
    volatile uint32_t CR2;  /* 0x10 */
    volatile uint32_t CR3;  /* 0x14 */
    volatile uint32_t GTPR; /* 0x18 */
} usart_regs_t;

_Static_assert(offsetof(usart_regs_t, CR1) == 0x0C, "USART_CR1 offset");

#define USART1 ((usart_regs_t *)0x40011000u)

#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE  (1u << 7)
#define USART_CR1_RE  (1u << 2)
#define USART_CR1_TE  (1u << 3)
#define USART_CR1_UE  (1u << 13)

#define RCC_APB2ENR_USART1EN (1u << 4)

#endif
