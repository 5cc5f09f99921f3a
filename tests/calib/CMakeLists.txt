# SPDX-License-Identifier: MIT
# C tests of the camera calibration (fits, files, the capture sequence); fc_area_test is in tests/hdr.
fc_area_test(calib test_calib_fit)
fc_area_test(calib test_calib_io)
set_tests_properties(calib.test_calib_io PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# The capture sequence with the simulated camera (its target makes "sim:" cameras open).
fc_area_test(calib test_calib_run)
target_link_libraries(test_calib_run PRIVATE filtercam_camera_sim)
set_tests_properties(calib.test_calib_run PROPERTIES TIMEOUT 300)
