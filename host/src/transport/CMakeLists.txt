# SPDX-License-Identifier: MIT
# Transports of libfiltercam: one folder per backend (libusb, socket, sim) behind the interface of transport.h.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/linkflags.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libusb/usb_find.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libusb/usb_transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/socket/socket_transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/uart/uart_transport.c
)
# fcsim (sim/) provides the in-process simulator and the filtercam-sim socket client.
target_link_libraries(filtercam PUBLIC PkgConfig::LIBUSB fcsim)
