# SPDX-License-Identifier: MIT
# The STM32F411 "Black Pill" port: startup, clocks, GPIO, timers, flash, watchdog, the OTG_FS driver of the USB stack,
# the HAL glue, and the images built from them (the firmware and the QEMU smoke test).
set(FC_PORT_LD ${CMAKE_CURRENT_SOURCE_DIR}/stm32f411ce.ld)

add_library(fcport_stm32f411 OBJECT
  startup.c boot.c clock.c fault.c flash_cfg.c gpio.c iwdg.c pins.c timer.c
  usb/dcd_otgfs.c usb/usb_lock.c)
target_include_directories(fcport_stm32f411 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/firmware/hal)
target_link_libraries(fcport_stm32f411 PUBLIC fcproto fcusbd)
filtercam_warnings(fcport_stm32f411)

# Links `target` with the memory map, writes .bin/.hex, prints the memory use and fails the build if the image is
# over budget. Only a FLASHABLE image links the image header (image_header.c: board, version, CRC), gets it stamped
# and gets a .dfu: the host flashes nothing without that header, so a test image cannot pass for firmware.
function(fc_firmware_image target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "FLASHABLE" "" "")
  set(elf $<TARGET_FILE:${target}>)
  set(stem ${CMAKE_CURRENT_BINARY_DIR}/${target})
  set_target_properties(${target} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${FC_PORT_LD})
  target_link_options(${target} PRIVATE -T${FC_PORT_LD} -Wl,--enable-non-contiguous-regions
    -Wl,-Map=${stem}.map -Wl,--print-memory-usage)
  filtercam_warnings(${target})
  set(stamp_cmd)
  set(dfu_cmd)
  set(dfu_file)
  if(arg_FLASHABLE)
    target_sources(${target} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/image_header.c)
    target_compile_definitions(${target} PRIVATE FC_FW_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}
      FC_FW_VERSION_MINOR=${PROJECT_VERSION_MINOR} FC_FW_VERSION_PATCH=${PROJECT_VERSION_PATCH})
    set(stamp_cmd COMMAND ${Python3_EXECUTABLE} ${FC_FW_TOOLS}/fcimage.py stamp ${elf})
    set(dfu_cmd COMMAND ${Python3_EXECUTABLE} ${FC_FW_TOOLS}/fcdfuse.py make ${elf} ${stem}.dfu)
    set(dfu_file ${stem}.dfu)
  endif()
  add_custom_command(TARGET ${target} POST_BUILD
    ${stamp_cmd}
    COMMAND ${CMAKE_OBJCOPY} -O binary --gap-fill 0xFF ${elf} ${stem}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex ${elf} ${stem}.hex
    ${dfu_cmd}
    COMMAND ${CMAKE_SIZE} ${elf}
    COMMAND ${Python3_EXECUTABLE} ${FC_FW_TOOLS}/fcsize.py ${elf}
            --flash-max ${FC_FW_FLASH_MAX} --ram-max ${FC_FW_RAM_MAX}
    BYPRODUCTS ${stem}.bin ${stem}.hex ${dfu_file} ${stem}.map
    VERBATIM)
endfunction()

# The firmware proper; the build id (IDENTIFY) is the commit checked out when CMake configured.
execute_process(COMMAND git rev-parse --short=8 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE FC_GIT_ID OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE FC_GIT_RC)
if(NOT FC_GIT_RC EQUAL 0 OR NOT FC_GIT_ID MATCHES "^[0-9a-f]+$")
  set(FC_GIT_ID 0)
endif()
add_executable(filtercam-fw main.c hal_stm32.c)
target_link_libraries(filtercam-fw PRIVATE fcport_stm32f411 fwcore)
target_compile_definitions(filtercam-fw PRIVATE FC_BUILD_ID=0x${FC_GIT_ID}u
  FC_FW_VERSION_MAJOR=${PROJECT_VERSION_MAJOR} FC_FW_VERSION_MINOR=${PROJECT_VERSION_MINOR}
  FC_FW_VERSION_PATCH=${PROJECT_VERSION_PATCH})
fc_firmware_image(filtercam-fw FLASHABLE)

# QEMU smoke image: the same startup, linker script, clock, timer and USB init paths, with a test main
# that checks .data/.bss/vector table and exits through semihosting (the ctest firmware.qemu_smoke below).
# Not FLASHABLE: no image header, no .dfu (`filtercam firmware flash` refuses its .bin/.elf).
add_executable(fc-qemu-smoke qemu/smoke_main.c qemu/semihost.c hal_stm32.c)
target_link_libraries(fc-qemu-smoke PRIVATE fcport_stm32f411 fwcore)
fc_firmware_image(fc-qemu-smoke)

# Firmware in the loop: the core with the port's HAL, linked over USART1 for QEMU's netduinoplus2 (no USB model);
# tests/firmware_port/qemu_fil.py drives it through the host's uart: transport.
add_executable(fc-qemu-fil qemu/fil_main.c qemu/uart_link.c hal_stm32.c)
target_link_libraries(fc-qemu-fil PRIVATE fcport_stm32f411 fwcore)
fc_firmware_image(fc-qemu-fil)

find_program(FC_QEMU_ARM qemu-system-arm)
if(FC_QEMU_ARM)
  add_test(NAME firmware.qemu_smoke
    COMMAND ${FC_QEMU_ARM} -M netduinoplus2 -display none -monitor none -serial null
            -semihosting-config enable=on,target=native -kernel $<TARGET_FILE:fc-qemu-smoke>)
  set_tests_properties(firmware.qemu_smoke PROPERTIES TIMEOUT 60
    PASS_REGULAR_EXPRESSION "smoke: 3 boots passed" FAIL_REGULAR_EXPRESSION "smoke: FAIL")
endif()
