# SPDX-License-Identifier: MIT
# HDR per position: bracket merge, automatic bracket, response recovery.
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_portable.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_avx2.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_avx512.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_bracket.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hdr_response.c
)
# The merge's block loops vectorise across pixels only at -O3 (GCC's -O2 cost model leaves them scalar), and its
# guarded divisions only without -ftrapping-math (the code never relies on floating-point traps).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge.c ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_portable.c
                            ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_avx2.c ${CMAKE_CURRENT_SOURCE_DIR}/hdr_merge_avx512.c
                            TARGET_DIRECTORY filtercam
                            PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math;-fno-math-errno")
