/* QEMU smoke test of the port (qemu-system-arm -M netduinoplus2, an STM32F405 model): three boots prove the
   vector table, reset path, .data copy, .bss clearing, the bounded clock/USB waits, the 64-bit microsecond
   clock with its TIM5 overflow interrupt, and the fault path (UsageFault -> safe outputs -> record -> reset). */
/* SPDX-License-Identifier: MIT */
#include <stdint.h>

#include "boot.h"
#include "clock.h"
#include "fault.h"
#include "fwcore/core.h"
#include "hal_stm32.h"
#include "pins.h"
#include "regs/scb.h"
#include "regs/tim.h"
#include "semihost.h"
#include "timer.h"
#include "usb/dcd_otgfs.h"
#include "usb/usbd.h"
#include "vectors.h"

#define SMOKE_MAGIC     0x5A0C0DE5u
#define CFSR_UNDEFINSTR (1u << 16)
#define EXC_USAGEFAULT  6u

extern volatile uint32_t fault_record[4];

/* Survives the resets between the phases. */
__attribute__((section(".noinit"))) static volatile uint32_t smoke_state[2]; /* magic, phase */

static volatile uint32_t data_word = 0x12345678u; /* .data */
static volatile uint32_t bss_word;                /* .bss */

static void check(int ok, uint32_t code, const char *what)
{
    if (!ok) {
        semihost_puts("smoke: FAIL ");
        semihost_puts(what);
        semihost_puts("\n");
        semihost_exit(code);
    }
    semihost_puts("smoke: ok   ");
    semihost_puts(what);
    semihost_puts("\n");
}

static size_t no_rx(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    (void)d;
    return n;
}

static void phase_boot(void)
{
    check(!boot_take_rom_request(), 10, "no bootloader request after power-on");
    clock_info_t clk = clock_init();
    /* QEMU's RCC reads as zero: HSERDY never rises, so the bounded wait must give up and stay on HSI. */
    check(clk.sysclk_hz == CLOCK_HSI_HZ && !clk.usb_ok, 11, "clock_init falls back to HSI when HSE is absent");
    pins_init();
    timer_init(clk, 0, 0);
    uint64_t t0 = timer_us64();
    timer_delay_us(1000u);
    check(timer_us64() > t0, 12, "TIM5 microsecond clock advances");

    static struct usbd dev;
    static struct hal_ops ops;
    static struct fw_core core;
    const uint32_t uid[3] = {1u, 2u, 3u}; /* QEMU has no signature area: reading the real UID would fault */
    const struct usbd_app app = {0, no_rx, 0, 0, 0, 0};
    usbd_init(&dev, uid, &app, &dcd_otgfs_ops, NULL);
    check(!dcd_otgfs_init(&dev), 13, "dcd_otgfs_init gives up on a controller that never reports idle");

    /* The real HAL glue and core on the target CPU: init (config from the unprogrammed slots -> defaults), then
       the main loop a thousand times. */
    hal_stm32_init(&ops, &dev, clk, uid);
    check(fw_core_init(&core, &ops) == FW_CORE_INIT_OK, 15, "fw_core_init accepts the STM32 hal_ops");
    for (int i = 0; i < 1000; i++) {
        fw_core_poll(&core);
    }
    check(fw_core_state(&core) >= FCP_STATE_UNHOMED && fw_core_state(&core) <= FCP_STATE_ESTOP, 16,
          "the core runs its main loop on the target");

    /* Overflow interrupt through vector 16 + IRQ_TIM5: shorten the period and watch the high word move. */
    TIM5->ARR = 999u;
    TIM5->EGR = TIM_EGR_UG;
    uint32_t hi_before = (uint32_t)(timer_us64() >> 32);
    for (uint32_t i = 0; i < 20000000u && (uint32_t)(timer_us64() >> 32) == hi_before; i++) {
    }
    check((uint32_t)(timer_us64() >> 32) != hi_before, 14, "TIM5 update interrupt reaches tim5_irq_handler");

    data_word = 0u;
    bss_word = 0xDEADBEEFu;
    smoke_state[0] = SMOKE_MAGIC;
    smoke_state[1] = 1u;
    semihost_puts("smoke: system reset\n");
    boot_system_reset();
}

static void phase_after_reset(void)
{
    check(data_word == 0x12345678u, 20, ".data copied from flash again after reset");
    check(bss_word == 0u, 21, ".bss cleared after reset");
    smoke_state[1] = 2u;
    semihost_puts("smoke: undefined instruction\n");
    __asm volatile("udf #0");
    check(0, 22, "UsageFault handler did not run");
}

static void phase_after_fault(void)
{
    check(fault_record[0] == FAULT_EXCEPTION, 30, "fault handler recorded the exception");
    check(fault_record[3] == EXC_USAGEFAULT, 31, "fault was taken as UsageFault (exception 6)");
    check((fault_record[1] & CFSR_UNDEFINSTR) != 0u, 32, "CFSR says undefined instruction");
    smoke_state[0] = 0u;
    semihost_puts("smoke: 3 boots passed\n");
    semihost_exit(0u);
}

int main(void)
{
    if (smoke_state[0] != SMOKE_MAGIC) {
        phase_boot();
    } else if (smoke_state[1] == 1u) {
        phase_after_reset();
    } else {
        phase_after_fault();
    }
    return 0;
}
