# SPDX-License-Identifier: MIT
# Transports of libfiltercam: one folder per backend (libusb, socket, sim) behind the interface of transport.h.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET GLOBAL libusb-1.0)
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/linkflags.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libusb/usb_find.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libusb/usb_transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/socket/socket_transport.c
  ${CMAKE_CURRENT_SOURCE_DIR}/uart/uart_transport.c
)
# fcsim_wire (sim/): the client of the filtercam-sim daemon's socket protocol, which the socket backend speaks.
target_link_libraries(filtercam PUBLIC PkgConfig::LIBUSB PRIVATE fcsim_wire)

# filtercam_sim: the in-process simulator transport, a library of its own so that libfiltercam carries no simulator.
add_library(filtercam_sim STATIC ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_transport.c
            ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_safety.c)
target_include_directories(filtercam_sim PRIVATE ${PROJECT_SOURCE_DIR}/host/src)
target_link_libraries(filtercam_sim PUBLIC filtercam fcsim)
filtercam_warnings(filtercam_sim)
