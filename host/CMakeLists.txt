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

add_subdirectory(src/common)
add_subdirectory(src/optics)
add_subdirectory(src/transport)
add_subdirectory(src/device)
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/errmsg.c)
add_subdirectory(src/calib)
add_subdirectory(src/hdr)
add_subdirectory(src/gpio)
add_subdirectory(src/photometry)
add_subdirectory(src/exr)
add_subdirectory(src/camera)
add_subdirectory(src/scan)

# Public vs internal: only FC_API functions (filtercam/export.h) are visible outside the library.
set_target_properties(filtercam fcresult PROPERTIES C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)

# libfiltercam.so: the installed library (the static archives above, whole, with the protocol codec fcproto, whose
# fcp_* functions are part of the API through gantry.h); built beside the static one, which the tree links.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/filtercam_shared.c "/* made of the archives linked whole */\ntypedef int fc_shared_unit_;\n")
add_library(filtercam_shared SHARED ${CMAKE_CURRENT_BINARY_DIR}/filtercam_shared.c)
set_target_properties(filtercam_shared PROPERTIES OUTPUT_NAME filtercam VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(filtercam_shared PRIVATE -Wl,--whole-archive $<TARGET_FILE:filtercam> $<TARGET_FILE:fcresult>
                      $<TARGET_FILE:fcproto> $<TARGET_FILE:fcsim_wire> -Wl,--no-whole-archive
                      filtercam)  # again, normally: its own dependencies (libusb, libcamera, OpenEXR, …) and C++ linking
add_dependencies(filtercam_shared filtercam fcresult fcproto fcsim_wire)
target_link_options(filtercam_shared PRIVATE -Wl,--no-undefined)
target_link_options(filtercam_shared PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/filtercam.map)
set_property(TARGET filtercam_shared APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/filtercam.map)

# Install rules (not in the Python wheel, which scikit-build installs from the same tree): the shared library, the
# public headers (filtercam/ and the protocol's fcproto/, which gantry.h uses) and a pkg-config file.
if(NOT SKBUILD)
  include(GNUInstallDirs)
  install(TARGETS filtercam_shared LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/filtercam ${PROJECT_SOURCE_DIR}/protocol/include/fcproto
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT devel
          PATTERN "*_sim.h" EXCLUDE)  # the simulator's API (filtercam_sim), which the installed library does not carry
  # relocatable: the prefix is found from the .pc file's own place, so `cmake --install --prefix DIR` works anywhere
  file(RELATIVE_PATH FILTERCAM_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/filtercam.pc.in ${CMAKE_CURRENT_BINARY_DIR}/filtercam.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/filtercam.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
          COMPONENT devel)
endif()
