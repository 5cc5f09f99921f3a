# SPDX-License-Identifier: MIT
# libfiltercam: the host C library. Each area adds its sources to the one target from its own folder.
add_library(filtercam STATIC)
target_include_directories(filtercam PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(filtercam PUBLIC fcproto Threads::Threads m)
filtercam_warnings(filtercam)
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/result.c)

add_subdirectory(src/optics)
add_subdirectory(src/transport)
add_subdirectory(src/device)
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/errmsg.c)
add_subdirectory(src/calib)
add_subdirectory(src/hdr)
add_subdirectory(src/gpio)
add_subdirectory(src/exr)
add_subdirectory(src/camera)
add_subdirectory(src/scan)
