/* Memory map of the STM32F411CE firmware: flash sectors, configuration slots, image header (RM0383 §2.3, §3.3 table 4). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_MEMORY_MAP_H
#define FC_STM32_MEMORY_MAP_H

/*
 * Flash (512 KiB main memory, RM0383 §3.3 table 4) as this firmware uses it:
 *
 *   sector 0  0x08000000 16 KiB  vector table (0x000..0x197), image header at 0x200, then code
 *   sector 1  0x08004000 16 KiB  configuration slot 0   (never written by the image)
 *   sector 2  0x08008000 16 KiB  configuration slot 1   (never written by the image)
 *   sector 3  0x0800C000 16 KiB  the rest of the image ...
 *   sector 4  0x08010000 64 KiB  ...
 *   sectors 5..7 0x08020000 128 KiB each (unused; the budget is 64 KiB)
 *
 * The configuration slots are the two small sectors after the vector sector: 16 KiB sectors erase in
 * typically 0.25 s (the 128 KiB ones take 1..2 s, during which every flash fetch, interrupts included,
 * stalls), and sector 0 must hold the vector table because the core boots from 0x08000000.
 * The DfuSe file carries the image as two elements around the hole, so flashing it never touches the
 * configuration.
 *
 * SRAM (128 KiB at 0x20000000): the main stack at the bottom (an overflow faults at 0x1FFFFFFC instead of
 * silently corrupting data), then .noinit (the bootloader request word, kept across a system reset),
 * .data and .bss. The linker script firmware/ports/stm32f411/stm32f411ce.ld states the same numbers and
 * the build checks them against these.
 */
#define FC_FLASH_BASE              0x08000000u
#define FC_FLASH_SECTOR_SIZE_SMALL 0x4000u
#define FC_CFG_SLOT0_ADDR          0x08004000u
#define FC_CFG_SLOT1_ADDR          0x08008000u
#define FC_CFG_SLOT_SIZE           0x4000u
#define FC_CFG_SLOT0_SECTOR        1u
#define FC_CFG_SLOT1_SECTOR        2u
#define FC_CFG_HOLE_OFFSET         (FC_CFG_SLOT0_ADDR - FC_FLASH_BASE)
#define FC_CFG_HOLE_SIZE           (2u * FC_CFG_SLOT_SIZE)
#define FC_IMAGE_HDR_OFFSET        0x200u

#define FC_SRAM_BASE 0x20000000u
#define FC_SRAM_SIZE 0x20000u

/* ROM bootloader (system memory, RM0383 §2.4 and AN2606): initial SP and reset vector. */
#define FC_SYSMEM_BASE 0x1FFF0000u

#endif
