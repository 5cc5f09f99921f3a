# SPDX-License-Identifier: MIT
# Simulator tests: units of the simulated hardware, the firmware core on it, faults, USB model, daemon, umockdev.
add_library(simtest STATIC simtest.c)
target_link_libraries(simtest PUBLIC fcsim fcproto)
filtercam_warnings(simtest)

foreach(t test_sim_parts test_sim_clock test_sim_motion test_sim_flash test_sim_faults test_sim_usb)
  add_executable(${t} ${t}.c)
  target_link_libraries(${t} PRIVATE simtest fcusbd m)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/sim/src)
  filtercam_warnings(${t})
  add_test(NAME ${t} COMMAND ${t})
endforeach()

# libusb's real code path against the controller presented as a USB device through umockdev (exit 77: umockdev
# missing, reported as skipped).
pkg_check_modules(LIBUSB_SIMTEST REQUIRED IMPORTED_TARGET libusb-1.0)
add_executable(sim_usb_identify sim_usb_identify.c)
target_link_libraries(sim_usb_identify PRIVATE simtest PkgConfig::LIBUSB_SIMTEST)
filtercam_warnings(sim_usb_identify)
add_test(NAME sim_umockdev_libusb
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/sim/umockdev/run.py --daemon $<TARGET_FILE:filtercam-sim>
                 --client-lib $<TARGET_FILE:fcsim_client> -- $<TARGET_FILE:sim_usb_identify>)
set_tests_properties(sim_umockdev_libusb PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

add_executable(test_sim_daemon test_sim_daemon.c)
target_link_libraries(test_sim_daemon PRIVATE simtest)
filtercam_warnings(test_sim_daemon)
add_test(NAME test_sim_daemon COMMAND test_sim_daemon $<TARGET_FILE:filtercam-sim>)
set_tests_properties(test_sim_daemon PROPERTIES TIMEOUT 120)
