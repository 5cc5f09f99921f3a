/* ROM bootloader request and jump (RM0383 §2.4 boot configuration, §7.2.1 SYSCFG_MEMRMP; AN2606 for the F411). */
/* SPDX-License-Identifier: MIT */
#include "boot.h"

#include "memory_map.h"
#include "regs/rcc.h"
#include "regs/scb.h"
#include "regs/syscfg.h"

/* Not zeroed by startup (section .noinit in stm32f411ce.ld); RAM keeps its contents over a system reset. */
__attribute__((section(".noinit"))) static volatile uint32_t boot_request[2];

void boot_system_reset(void)
{
    __asm volatile("dsb" ::: "memory");
    SCB->AIRCR = SCB_AIRCR_VECTKEY | (SCB->AIRCR & SCB_AIRCR_PRIGROUP_MASK) | SCB_AIRCR_SYSRESETREQ;
    __asm volatile("dsb" ::: "memory");
    for (;;) {
    }
}

void boot_request_rom(void)
{
    __asm volatile("cpsid i" ::: "memory");
    boot_request[0] = BOOT_ROM_MAGIC;
    boot_request[1] = ~BOOT_ROM_MAGIC;
    boot_system_reset();
}

bool boot_take_rom_request(void)
{
    bool requested = boot_request[0] == BOOT_ROM_MAGIC && boot_request[1] == ~BOOT_ROM_MAGIC;
    boot_request[0] = 0u;
    boot_request[1] = 0u;
    return requested;
}

void boot_jump_rom(void)
{
    /* SYSCFG needs its clock to accept the remap; the read back makes sure the enable has landed. */
    RCC->APB2ENR |= RCC_APB2ENR_SYSCFGEN;
    (void)RCC->APB2ENR;
    SYSCFG->MEMRMP = (SYSCFG->MEMRMP & ~SYSCFG_MEMRMP_MEM_MODE_MASK) | SYSCFG_MEMRMP_MEM_MODE_SYSTEM;
    const volatile uint32_t *rom = (const volatile uint32_t *)FC_SYSMEM_BASE;
    uint32_t sp = rom[0];
    uint32_t pc = rom[1];
    __asm volatile("msr msp, %0\n\t"
                   "isb\n\t"
                   "bx %1" ::"r"(sp),
                   "r"(pc)
                   : "memory");
    for (;;) {
    }
}
