# SPDX-License-Identifier: MIT
# Camera tests: the V4L2 backend against a fake device at the ioctl boundary (the same program runs against a real
# driver when given its /dev/videoN), the libcamera shim without a camera, the sensor model and the simulated camera.
fc_host_test(test_camera_v4l2 test_camera_v4l2.c fake_v4l2.c)
target_include_directories(test_camera_v4l2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_test(NAME host.camera.v4l2_fake COMMAND test_camera_v4l2)
fc_host_test(test_sensor_model test_sensor_model.c)
target_include_directories(test_sensor_model PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_test(NAME host.camera.sensor_model COMMAND test_sensor_model)
fc_host_test(test_camera_sim test_camera_sim.c)
target_include_directories(test_camera_sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(test_camera_sim PRIVATE filtercam_camera_sim)
add_test(NAME host.camera.sim COMMAND test_camera_sim)
set_tests_properties(host.camera.sim PROPERTIES TIMEOUT 300)
fc_host_test(test_camera_libcamera test_camera_libcamera.c)
target_include_directories(test_camera_libcamera PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_test(NAME host.camera.libcamera COMMAND test_camera_libcamera)
