# SPDX-License-Identifier: MIT
# Step-interrupt cost bench (see README.md; run.py drives it under callgrind and ptrace).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_executable(fw_bench_isr isr_count.c isr_bench.c)
  target_link_libraries(fw_bench_isr PRIVATE fwcore)
  filtercam_warnings(fw_bench_isr)
endif()
