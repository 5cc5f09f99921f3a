# SPDX-License-Identifier: MIT
# Camera tests: the V4L2 backend against a fake device at the ioctl boundary (the same program runs against a real
# driver when given its /dev/videoN), the libcamera shim without a camera, the sensor model and the simulated camera.
fc_host_test(test_camera_v4l2 test_camera_v4l2.c fake_v4l2.c)
target_include_directories(test_camera_v4l2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(test_camera_v4l2 PRIVATE filtercam_sim fcsim)
add_test(NAME host.camera.v4l2_fake COMMAND test_camera_v4l2)
# The same backend against a real driver (vivid, v4l2loopback): FILTERCAM_TEST_V4L2_DEVICE=/dev/videoN.
add_test(NAME host.camera.v4l2_device COMMAND test_camera_v4l2 --env)
set_tests_properties(host.camera.v4l2_device PROPERTIES SKIP_RETURN_CODE 77)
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
if(TARGET filtercam_libcamera)
  add_test(NAME host.camera.libcamera COMMAND test_camera_libcamera)
  set_tests_properties(host.camera.libcamera PROPERTIES
                       ENVIRONMENT FILTERCAM_LIBCAMERA_MODULE=$<TARGET_FILE:filtercam_libcamera>)
endif()
# The module missing: a clear FC_ERR_UNSUPPORTED, the other backends unaffected.
add_test(NAME host.camera.libcamera_module_missing COMMAND test_camera_libcamera --missing)
set_tests_properties(host.camera.libcamera_module_missing PROPERTIES
                     ENVIRONMENT FILTERCAM_LIBCAMERA_MODULE=${CMAKE_CURRENT_BINARY_DIR}/no-such-dir/libfiltercam-libcamera.so)
