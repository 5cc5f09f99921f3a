# SPDX-License-Identifier: MIT
# Camera tests: the V4L2 backend against a fake device at the ioctl boundary (the same program runs against a real
# driver when given its /dev/videoN), the libcamera shim without a camera, the sensor model and the simulated camera.
fc_host_test(test_camera_v4l2 test_camera_v4l2.c fake_v4l2.c)
target_include_directories(test_camera_v4l2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_test(NAME host.camera.v4l2_fake COMMAND test_camera_v4l2)
