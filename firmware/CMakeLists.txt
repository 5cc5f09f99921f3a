# SPDX-License-Identifier: MIT
# Cross build of the controller firmware (cmake --preset firmware): the portable core and the STM32F411 port,
# linked into build/firmware/firmware/ports/stm32f411/filtercam-fw.{elf,bin,hex,dfu}.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
enable_testing() # ctest --test-dir build/firmware/firmware runs the QEMU smoke test

# Budget checked after every link (CI fails above it): 64 KiB of flash, 32 KiB of static RAM (stack included).
set(FC_FW_FLASH_MAX 65536 CACHE STRING "flash budget of the firmware image in bytes")
set(FC_FW_RAM_MAX 32768 CACHE STRING "static RAM budget (.data + .bss + .noinit + stack) in bytes")
set(FC_FW_TOOLS ${CMAKE_CURRENT_SOURCE_DIR}/tools)

# Position-independent code (set for the host build at the top level) only costs size and speed here.
set(CMAKE_POSITION_INDEPENDENT_CODE OFF)
set_target_properties(fcproto PROPERTIES POSITION_INDEPENDENT_CODE OFF)

add_subdirectory(core)
add_subdirectory(usb)
add_subdirectory(ports/stm32f411)
