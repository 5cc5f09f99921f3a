# SPDX-License-Identifier: MIT
# libfiltercam: the host C library. Each area adds its sources to the one target from its own folder.
add_library(filtercam STATIC)
target_include_directories(filtercam PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(filtercam PUBLIC fcproto Threads::Threads m)
filtercam_warnings(filtercam)

# fcresult: the one result-code table (filtercam/result.h), shared by libfiltercam and the simulator.
add_library(fcresult STATIC src/result.c)
target_include_directories(fcresult PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fcresult PUBLIC fcproto)
filtercam_warnings(fcresult)
target_link_libraries(filtercam PUBLIC fcresult)

add_subdirectory(src/optics)
add_subdirectory(src/transport)
add_subdirectory(src/device)
