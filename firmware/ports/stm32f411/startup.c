/* Vector table and reset handler: ROM-bootloader check, FPU enable, .data copy, .bss clear, main() (PM0214 §2.3.4). */
/* SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <string.h>

#include "boot.h"
#include "fault.h"
#include "regs/nvic.h"
#include "regs/scb.h"
#include "vectors.h"

/* Symbols of stm32f411ce.ld. */
extern uint32_t __stack_top[];
extern uint32_t __data_start[], __data_end[], __data_load[];
extern uint32_t __bss_start[], __bss_end[];

typedef void (*vector_t)(void);

#define VECTOR_COUNT (16 + IRQ_COUNT)

/* Entry 0 is the initial main stack pointer, 1 the reset vector, then exceptions 2..15 and IRQ 0..85.
   Every entry not named below (reserved slots, unused interrupts) goes to fault_handler: an unexpected
   interrupt is a firmware bug and must end in the safe state, not in a jump to address 0. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector"), used)) const vector_t fc_vector_table[VECTOR_COUNT] = {
    [2 ... VECTOR_COUNT - 1] = fault_handler,
    [0] = (vector_t)(uintptr_t)__stack_top,
    [1] = reset_handler,
    [16 + IRQ_TIM2] = tim2_irq_handler,
    [16 + IRQ_TIM5] = tim5_irq_handler,
    [16 + IRQ_OTG_FS] = otg_fs_irq_handler,
};
#pragma GCC diagnostic pop

_Static_assert(VECTOR_COUNT == 102, "STM32F411 has 86 interrupts");

void reset_handler(void)
{
    /* 1. A bootloader request from DFU_DETACH: leave before touching clocks or RAM contents. */
    if (boot_take_rom_request()) {
        boot_jump_rom();
    }
    /* 2. FPU full access before any floating-point instruction (PM0214 §4.6.1). */
    SCB_CPACR |= SCB_CPACR_FPU_FULL;
    __asm volatile("dsb\n\tisb" ::: "memory");
    /* 3. C runtime: initialised data from flash, zeroed bss. */
    memcpy(__data_start, __data_load, (size_t)((uintptr_t)__data_end - (uintptr_t)__data_start));
    memset(__bss_start, 0, (size_t)((uintptr_t)__bss_end - (uintptr_t)__bss_start));
    /* 4. Divide by zero traps, faults get their own handlers rather than escalating silently. */
    SCB->CCR |= SCB_CCR_DIV_0_TRP;
    SCB->SHCSR |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA;
    (void)main();
    fault_reset(FAULT_MAIN_RETURNED);
}

void fault_handler(void)
{
    fault_reset(FAULT_EXCEPTION);
}
