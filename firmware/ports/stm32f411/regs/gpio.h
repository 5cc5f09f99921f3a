/* General-purpose I/O (GPIO) register map (RM0383 §8.4). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_GPIO_H
#define FC_STM32_REGS_GPIO_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t MODER;   /* 0x00 2 bits/pin: 00 in, 01 out, 10 AF, 11 analog (§8.4.1) */
    volatile uint32_t OTYPER;  /* 0x04 1 bit/pin: 0 push-pull, 1 open drain */
    volatile uint32_t OSPEEDR; /* 0x08 2 bits/pin */
    volatile uint32_t PUPDR;   /* 0x0C 2 bits/pin: 00 none, 01 pull-up, 10 pull-down */
    volatile uint32_t IDR;     /* 0x10 input data */
    volatile uint32_t ODR;     /* 0x14 output data */
    volatile uint32_t BSRR;    /* 0x18 atomic set (low half) / reset (high half) (§8.4.7) */
    volatile uint32_t LCKR;    /* 0x1C */
    volatile uint32_t AFR[2];  /* 0x20 AFRL, 0x24 AFRH: 4 bits/pin */
} gpio_regs_t;

_Static_assert(offsetof(gpio_regs_t, BSRR) == 0x18, "GPIO_BSRR offset");
_Static_assert(offsetof(gpio_regs_t, AFR) == 0x20, "GPIO_AFRL offset");

#define GPIO_PORT(n) ((gpio_regs_t *)(0x40020000u + 0x400u * (uint32_t)(n))) /* 0=A .. 4=E, 7=H */

#define GPIO_MODE_INPUT  0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF     2u
#define GPIO_MODE_ANALOG 3u

#define GPIO_PULL_NONE 0u
#define GPIO_PULL_UP   1u
#define GPIO_PULL_DOWN 2u

#define GPIO_SPEED_LOW       0u
#define GPIO_SPEED_HIGH      2u
#define GPIO_SPEED_VERY_HIGH 3u

#endif
