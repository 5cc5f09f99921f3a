# SPDX-License-Identifier: MIT
# C tests of the host device layer; the gantry scenarios run over the three paths to the simulator.
function(fc_host_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE filtercam)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/host/src ${CMAKE_CURRENT_SOURCE_DIR}
                             ${CMAKE_CURRENT_SOURCE_DIR}/device)
  filtercam_warnings(${name})
endfunction()

fc_host_test(test_result test_result.c)
add_test(NAME host.result COMMAND test_result)
fc_host_test(test_clocksync device/test_clocksync.c)
add_test(NAME host.device.clocksync COMMAND test_clocksync)
fc_host_test(test_evqueue device/test_evqueue.c)
add_test(NAME host.device.evqueue COMMAND test_evqueue)
fc_host_test(test_gantry_fake device/test_gantry_fake.c device/fakedev.c)
add_test(NAME host.device.gantry_fake COMMAND test_gantry_fake)

fc_host_test(test_gantry_paths device/test_gantry_paths.c)
target_link_libraries(test_gantry_paths PRIVATE fcsim_harness)
add_test(NAME host.gantry.inproc COMMAND test_gantry_paths inproc)
add_test(NAME host.gantry.socket COMMAND test_gantry_paths socket $<TARGET_FILE:filtercam-sim>)
# libusb's real code path against the simulated controller presented as a USB device by umockdev.
add_test(NAME host.gantry.usb
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/sim/umockdev/run.py --daemon $<TARGET_FILE:filtercam-sim>
                 --daemon-arg=--flash --daemon-arg=${CMAKE_CURRENT_BINARY_DIR}/usb-path-flash.bin
                 -- $<TARGET_FILE:test_gantry_paths> usb)
# The bridge answers USB requests from a Python main loop that also runs the simulator in chunks: give its
# responses more than the protocol's 20 ms USB margin (a real link answers in about a millisecond).
set_tests_properties(host.gantry.usb PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT FILTERCAM_LINK_MARGIN_MS=250)
set_tests_properties(host.gantry.inproc host.gantry.socket host.gantry.usb host.device.gantry_fake
                     PROPERTIES TIMEOUT 300)
add_subdirectory(camera)

fc_host_test(test_exr exr/test_exr.c)
add_test(NAME host.exr.roundtrip COMMAND test_exr - ${CMAKE_CURRENT_SOURCE_DIR}/exr/incompressible_chunk.f32)
add_test(NAME host.exr.external_readers COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/exr/external_readers.sh $<TARGET_FILE:test_exr>)
fc_host_test(test_journal scan/test_journal.c)
add_test(NAME host.scan.journal COMMAND test_journal)
fc_host_test(test_sequencer scan/test_sequencer.c camera/fake_v4l2.c)
target_link_libraries(test_sequencer PRIVATE filtercam_camera_sim)
add_test(NAME host.scan.sequencer COMMAND test_sequencer)
set_tests_properties(host.scan.sequencer PROPERTIES TIMEOUT 300)
add_test(NAME host.scan.sequencer_gpio
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/sim/umockdev/run_gpio.py -- $<TARGET_FILE:test_sequencer> gpio)
set_tests_properties(host.scan.sequencer_gpio PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
# Whole sessions against the simulator over each path: the integration tier.
set_tests_properties(host.gantry.inproc host.gantry.socket host.gantry.usb PROPERTIES LABELS integration)
