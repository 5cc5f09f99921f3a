# SPDX-License-Identifier: MIT
# C tests of the camera calibration (fits from dark and flat frames, application) on the tests' sensor model.
function(fc_calib_test name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(${name} PRIVATE filtercam)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
  filtercam_warnings(${name})
  add_test(NAME calib.${name} COMMAND ${name})
endfunction()
fc_calib_test(test_calib_fit)
fc_calib_test(test_calib_io)
set_tests_properties(calib.test_calib_io PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# The capture sequence with the simulated camera (its target makes "sim:" cameras open).
fc_calib_test(test_calib_run)
target_link_libraries(test_calib_run PRIVATE filtercam_camera_sim)
set_tests_properties(calib.test_calib_run PROPERTIES TIMEOUT 300)
