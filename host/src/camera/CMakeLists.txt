# SPDX-License-Identifier: MIT
# Cameras: the core of the camera API and the V4L2 backend go into libfiltercam, libcamera into its own module; the simulated
# camera links the simulator and is its own target, filtercam_camera_sim (an object library: linking it makes
# "sim:" URIs open).
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/camera.c
  ${CMAKE_CURRENT_SOURCE_DIR}/format.c
  ${CMAKE_CURRENT_SOURCE_DIR}/sensor/sensor_model.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_sys.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_io.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_camera.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_controls.c
  ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_stream.c
  ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_formats.c
)
# libcamera: libfiltercam holds only the loader; the shim is the module libfiltercam-libcamera.so, dlopen()ed when a
# libcamera: URI is opened or cameras are listed (libcamera_module.h), so libcamera and liblttng-ust load only then.
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/camera_backend.c
               ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_loader.c)
target_link_libraries(filtercam PRIVATE ${CMAKE_DL_LIBS})
pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
if(LIBCAMERA_FOUND)
  # The module carries its own copy of the backend helpers it uses (libfiltercam's internal symbols are hidden).
  add_library(filtercam_libcamera MODULE
    ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_camera.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_formats.c
    ${CMAKE_CURRENT_SOURCE_DIR}/camera_backend.c
    ${CMAKE_CURRENT_SOURCE_DIR}/format.c)
  target_include_directories(filtercam_libcamera PRIVATE ${PROJECT_SOURCE_DIR}/host/include ${PROJECT_SOURCE_DIR}/host/src
                             ${PROJECT_SOURCE_DIR}/protocol/include)
  target_link_libraries(filtercam_libcamera PRIVATE PkgConfig::LIBCAMERA Threads::Threads m)
  set_target_properties(filtercam_libcamera PROPERTIES OUTPUT_NAME filtercam-libcamera PREFIX lib)
  target_link_options(filtercam_libcamera PRIVATE -Wl,--no-undefined
                      -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_module.map)
  set_property(TARGET filtercam_libcamera APPEND PROPERTY LINK_DEPENDS
               ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/libcamera_module.map)
  filtercam_warnings(filtercam_libcamera)
  # Built with libfiltercam, installed beside it (libdir) or, in the wheel, beside filtercam._core.
  add_dependencies(filtercam filtercam_libcamera)
  if(SKBUILD)
    install(TARGETS filtercam_libcamera LIBRARY DESTINATION filtercam)
  else()
    include(GNUInstallDirs)
    install(TARGETS filtercam_libcamera LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel)
  endif()
else()
  message(STATUS "libcamera not found: no libcamera module; libcamera: URIs report it missing (FC_ERR_UNSUPPORTED)")
endif()

add_library(filtercam_camera_sim OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_camera.c)
target_link_libraries(filtercam_camera_sim PUBLIC filtercam filtercam_sim fcsim)
filtercam_warnings(filtercam_camera_sim)
