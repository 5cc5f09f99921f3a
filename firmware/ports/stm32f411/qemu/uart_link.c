/* USART1 protocol link of the firmware-in-the-loop image (see uart_link.h). */
/* SPDX-License-Identifier: MIT */
#include "uart_link.h"

#include "../regs/rcc.h"
#include "../regs/usart.h"
#include "../wait.h"

#define LINK_BAUD 115200u
#define TX_POLLS  100000u /* a stuck transmitter drops the rest instead of hanging the main loop */

void uart_link_init(clock_info_t clk)
{
    RCC->APB2ENR |= RCC_APB2ENR_USART1EN;
    (void)RCC->APB2ENR;
    /* APB2 runs at SYSCLK in both clock set-ups of clock.c (HSI 16 MHz, PLL 96 MHz). */
    USART1->BRR = (clk.sysclk_hz + LINK_BAUD / 2u) / LINK_BAUD;
    USART1->CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE;
}

void uart_link_poll(struct fw_core *core)
{
    while ((USART1->SR & USART_SR_RXNE) != 0u && fw_core_link_rx_space(core) > 0u) {
        uint8_t b = (uint8_t)USART1->DR;
        (void)fw_core_link_rx(core, &b, 1u);
    }
}

size_t uart_link_tx(void *ctx, const uint8_t *data, size_t n)
{
    (void)ctx;
    for (size_t i = 0; i < n; i++) {
        if (!wait_bits(&USART1->SR, USART_SR_TXE, USART_SR_TXE, TX_POLLS)) {
            return i;
        }
        USART1->DR = data[i];
    }
    return n;
}
