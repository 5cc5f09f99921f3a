# SPDX-License-Identifier: MIT
# Host tests of the firmware's USB device stack (firmware/usb) against a fake controller, and of the port's
# image tools (header stamping, DfuSe writer, size budget).
set(FC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(FC_PORT ${FC_ROOT}/firmware/ports/stm32f411)

add_library(fc_usbd_host STATIC ${CMAKE_CURRENT_SOURCE_DIR}/fake_dcd.c)
target_include_directories(fc_usbd_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${FC_ROOT}/tests/common)
target_link_libraries(fc_usbd_host PUBLIC fcusbd)
filtercam_warnings(fc_usbd_host)

foreach(name test_usbd_control test_usbd_bulk)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE fc_usbd_host)
  filtercam_warnings(${name})
  add_test(NAME firmware_port.${name} COMMAND ${name})
endforeach()

find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME firmware_port.tools
    COMMAND ${Python3_EXECUTABLE} -m unittest -v test_fwtools
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(firmware_port.tools PROPERTIES
    ENVIRONMENT "PYTHONPATH=${FC_ROOT}/firmware/tools;PYTHONDONTWRITEBYTECODE=1;FC_PORT_DIR=${FC_PORT}")
endif()
