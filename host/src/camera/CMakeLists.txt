# SPDX-License-Identifier: MIT
# Cameras: the core of the camera API and the V4L2 and libcamera backends go into libfiltercam; the simulated
# camera links the simulator and is its own target, filtercam_camera_sim (an object library: linking it makes
# "sim:" URIs open).
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/camera.c
  ${CMAKE_CURRENT_SOURCE_DIR}/format.c
  ${CMAKE_CURRENT_SOURCE_DIR}/sensor/sensor_model.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_sys.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_camera.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_controls.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_stream.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_formats.c
)
pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
if(LIBCAMERA_FOUND)
  target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_camera.cpp)
  target_link_libraries(filtercam PRIVATE PkgConfig::LIBCAMERA)
else()
  message(STATUS "libcamera not found: the libcamera: camera backend reports itself unavailable")
  target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_absent.c)
endif()

add_library(filtercam_camera_sim OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_camera.c)
target_link_libraries(filtercam_camera_sim PUBLIC filtercam fcsim)
filtercam_warnings(filtercam_camera_sim)
