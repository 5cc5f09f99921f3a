# SPDX-License-Identifier: MIT
# fcsim_harness: one simulated controller reached over one of the three paths (in process, daemon socket, USB through
# umockdev) with a side channel to observe and fault it; shared by the C tests and the benchmarks.
add_library(fcsim_harness STATIC simpath.c)
target_include_directories(fcsim_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fcsim_harness PUBLIC filtercam_sim fcsim)
filtercam_warnings(fcsim_harness)
