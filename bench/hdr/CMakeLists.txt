# SPDX-License-Identifier: MIT
# HDR benchmark in C: where the merge's time goes (bench_merge.py compares it with numpy and OpenCV).
add_executable(bench_merge_traffic bench_merge_traffic.c)
target_include_directories(bench_merge_traffic PRIVATE ${PROJECT_SOURCE_DIR}/bench/camera ${PROJECT_SOURCE_DIR}/host/src)
target_link_libraries(bench_merge_traffic PRIVATE filtercam m)
filtercam_warnings(bench_merge_traffic)
