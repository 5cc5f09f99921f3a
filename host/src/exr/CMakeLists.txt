# SPDX-License-Identifier: MIT
# OpenEXR images (the OpenEXR C library, OpenEXRCore) with atomic writes: the data set, raw frames, light fields.
find_package(OpenEXR 3.1 CONFIG REQUIRED)
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/atomic_file.c
  ${CMAKE_CURRENT_SOURCE_DIR}/exr_common.c
  ${CMAKE_CURRENT_SOURCE_DIR}/exr_write.c
  ${CMAKE_CURRENT_SOURCE_DIR}/exr_read.c
)
target_link_libraries(filtercam PUBLIC OpenEXR::OpenEXRCore)
