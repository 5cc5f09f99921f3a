/* SPDX-License-Identifier: MIT */
/* Linker script of the filtercam STM32F411CE firmware. The memory map and its reasons are in memory_map.h;
   the numbers here must match it (fcimage.py checks the hole against the header, the ASSERTs below the rest).
   Link with --enable-non-contiguous-regions: code fills sector 0 after the header and continues at sector 3. */

ENTRY(reset_handler)

MEMORY
{
  FLASH_S0 (rx) : ORIGIN = 0x08000000, LENGTH = 16K    /* sector 0 */
  FLASH_CFG (r) : ORIGIN = 0x08004000, LENGTH = 32K    /* sectors 1 and 2: configuration slots, kept free */
  FLASH (rx)    : ORIGIN = 0x0800C000, LENGTH = 464K   /* sectors 3..7 */
  RAM (rwx)     : ORIGIN = 0x20000000, LENGTH = 128K
}

__fc_stack_size = 4K;

SECTIONS
{
  .isr_vector ORIGIN(FLASH_S0) :
  {
    KEEP(*(.isr_vector))
  } > FLASH_S0

  .fc_header ORIGIN(FLASH_S0) + 0x200 :
  {
    __fc_header_start = .; /* keeps the section (and its address) in test images, which have no header */
    KEEP(*(.fc_header))
  } > FLASH_S0

  /* Whatever code and constants fit in the rest of sector 0 ... */
  .text_s0 :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
  } > FLASH_S0

  /* ... and the remainder after the configuration sectors. */
  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
  } > FLASH

  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    . = . + __fc_stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

  .noinit (NOLOAD) :
  {
    . = ALIGN(4);
    *(.noinit .noinit.*)
    . = ALIGN(4);
  } > RAM

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM AT > RAM   /* load address = run address: no loader zero-fills flash behind .data */

  __fc_cfg_start = ORIGIN(FLASH_CFG);
  __fc_cfg_end = ORIGIN(FLASH_CFG) + LENGTH(FLASH_CFG);

  /DISCARD/ : { *(.ARM.attributes.discard) }
}

ASSERT(SIZEOF(.isr_vector) <= 0x200, "vector table overlaps the image header")
ASSERT(ADDR(.fc_header) == 0x08000200, "image header not at flash offset 0x200")
ASSERT(__stack_top == 0x20000000 + __fc_stack_size, "stack not at the bottom of SRAM")
