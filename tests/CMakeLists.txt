# SPDX-License-Identifier: MIT
# C tests, one folder per component, mirroring the source tree.
add_subdirectory(optics)
add_subdirectory(protocol)
add_subdirectory(firmware)
add_subdirectory(firmware_port)
add_subdirectory(host)
add_subdirectory(sim)
add_subdirectory(install)
add_subdirectory(hdr)
add_subdirectory(calib)
add_subdirectory(gpio)
add_subdirectory(photometry)
add_subdirectory(vm)
