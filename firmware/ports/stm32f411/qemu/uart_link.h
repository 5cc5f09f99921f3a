/* The protocol link over USART1 for the firmware-in-the-loop image under QEMU (netduinoplus2): the same frames as
   over USB, as one byte stream. Polled: QEMU's USART model holds the next byte back until DR is read, so nothing
   is lost however slowly the main loop reads (on hardware this would need the RXNE interrupt or DMA). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_QEMU_UART_LINK_H
#define FC_QEMU_UART_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "clock.h"
#include "fwcore/core.h"

/* USART1 on, 8N1 at 115200 baud from the APB2 clock. */
void uart_link_init(clock_info_t clk);

/* Hands every received byte to the core while it has room (main loop). */
void uart_link_poll(struct fw_core *core);

/* hal_ops.link_tx: sends all n bytes (waits for the transmitter); ctx unused. */
size_t uart_link_tx(void *ctx, const uint8_t *data, size_t n);

#endif
