# SPDX-License-Identifier: MIT
# Round-trip latency and command rate of the gantry client over the three paths, against a raw-transport echo.
add_executable(bench_device bench_device.c)
target_link_libraries(bench_device PRIVATE fcsim_harness)
target_include_directories(bench_device PRIVATE ${PROJECT_SOURCE_DIR}/host/src)
filtercam_warnings(bench_device)
