/* Clock tree: 25 MHz HSE -> PLL -> 96 MHz SYSCLK/HCLK, 48 MHz USB, APB1 48 MHz (timers 96 MHz), APB2 96 MHz. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_CLOCK_H
#define FC_STM32_CLOCK_H

#include <stdbool.h>
#include <stdint.h>

/* PLL from RM0383 §6.3.2: f_VCO = 25 MHz / M * N, SYSCLK = f_VCO / P, USB = f_VCO / Q.
   M = 25 gives the 1 MHz VCO input (allowed 1..2 MHz), N = 192 a 192 MHz VCO (allowed 100..432 MHz),
   P = 2 the 96 MHz SYSCLK (max 100 MHz) and Q = 4 exactly 48 MHz for OTG_FS, which needs 48 MHz +-0.25 %.
   96 MHz is the fastest SYSCLK below 100 MHz that also divides to 48 MHz. */
#define CLOCK_HSE_HZ    25000000u
#define CLOCK_PLLM      25u
#define CLOCK_PLLN      192u
#define CLOCK_PLLP      2u
#define CLOCK_PLLQ      4u
#define CLOCK_SYSCLK_HZ (CLOCK_HSE_HZ / CLOCK_PLLM * CLOCK_PLLN / CLOCK_PLLP)
#define CLOCK_USB_HZ    (CLOCK_HSE_HZ / CLOCK_PLLM * CLOCK_PLLN / CLOCK_PLLQ)
/* 3 wait states for 90 < HCLK <= 100 MHz at 2.7..3.6 V (RM0383 §3.4.1 table 5). */
#define CLOCK_FLASH_WS  3u
/* Reset clock: the 16 MHz HSI. */
#define CLOCK_HSI_HZ    16000000u

_Static_assert(CLOCK_SYSCLK_HZ == 96000000u, "SYSCLK must be 96 MHz");
_Static_assert(CLOCK_USB_HZ == 48000000u, "USB clock must be 48 MHz");

/* The clocks in effect after clock_init(). */
typedef struct {
    uint32_t sysclk_hz;     /* = HCLK */
    uint32_t apb1_timer_hz; /* TIM2..TIM5 kernel clock: 2 x PCLK1 when APB1 is divided */
    bool usb_ok;            /* the 48 MHz USB clock is running from the crystal */
} clock_info_t;

/* Brings up HSE and the PLL. Every hardware wait has a bounded loop: if the crystal or the PLL does not
   come up (a broken board, or QEMU, whose RCC reads as zero), the chip stays on the 16 MHz HSI and USB
   is reported unusable instead of hanging before the watchdog and the safe outputs are set up. */
clock_info_t clock_init(void);

/* The clocks chosen by the last clock_init() (HSI values before it). */
clock_info_t clock_get(void);

#endif
