/* Firmware in the loop under QEMU (qemu-system-arm -M netduinoplus2, an STM32F405): the port's startup, clocks,
   timers and HAL glue with the unchanged core, reached over USART1 instead of USB (QEMU has no USB device model).
   The host drives it with the `uart:` transport (tests/firmware_port/qemu_fil.py). */
/* SPDX-License-Identifier: MIT */
#include <stdbool.h>

#include "clock.h"
#include "fault.h"
#include "fwcore/core.h"
#include "hal_stm32.h"
#include "pins.h"
#include "timer.h"
#include "uart_link.h"

static struct fw_core core;
static struct hal_ops ops;

/* QEMU 7.2's timer model raises only update interrupts, not the output-compare ones the port's step timer uses
   (TIM2 CC1): the compare is checked in the main loop instead, on the same free-running TIM2 count. The step
   interrupt's code runs unchanged, only later by up to one main-loop pass. */
static volatile bool step_armed;
static volatile uint32_t step_at;

static void fil_timer_arm(void *ctx, uint32_t at)
{
    (void)ctx;
    step_at = at;
    step_armed = true;
}

static void fil_timer_stop(void *ctx)
{
    (void)ctx;
    step_armed = false;
}

static void fil_step_poll(void)
{
    if (step_armed && (int32_t)(timer_step_now() - step_at) >= 0) {
        step_armed = false;
        fw_core_step_isr(&core);
    }
}

static void on_step(void *arg)
{
    fw_core_step_isr((struct fw_core *)arg);
}

int main(void)
{
    clock_info_t clk = clock_init();
    pins_init();
    timer_init(clk, on_step, &core);
    /* QEMU has no signature area (reading the real UID would fault): a fixed id, "QEMU" + 1. */
    const uint32_t uid[3] = {0x51454D55u, 0u, 1u};
    hal_stm32_init(&ops, NULL, clk, uid);
    ops.link_tx = uart_link_tx;
    ops.link_rx_resume = NULL; /* uart_link_poll offers bytes again on every pass */
    ops.timer_arm = fil_timer_arm;
    ops.timer_stop = fil_timer_stop;
    /* The emulated board wires no switches, e-stop or supply sense (GPIO reads 0), and its flash controller is
       a stub: declare neither, so the core does not act on absent inputs or promise persistence. */
    ops.inputs_present = 0u;
    ops.flags = 0u;
    if (fw_core_init(&core, &ops) != FW_CORE_INIT_OK) {
        fault_reset(FAULT_CORE_INIT);
    }
    uart_link_init(clk);
    for (;;) {
        uart_link_poll(&core);
        fil_step_poll();
        fw_core_poll(&core);
        fil_step_poll();
    }
}
