# SPDX-License-Identifier: MIT
# fcusbd: the firmware's portable USB device stack (chapter 9, descriptors, vendor bulk interface, DFU run-time,
# MS OS 2.0) behind a device controller driver (dcd.h). Linked by the STM32 port (OTG_FS driver), the simulator
# (in-process host and Linux raw_gadget drivers) and the stack's host tests (a fake controller).
add_library(fcusbd STATIC usbd.c usbd_control.c usbd_dfu.c usbd_vendor.c)
target_include_directories(fcusbd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(fcusbd PUBLIC fcproto)
filtercam_warnings(fcusbd)
