# SPDX-License-Identifier: MIT
# Optics: bases, dual filters, quadrature, scan geometry, reconstruction (and the forward model) — a plain list.
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/filter.c
  ${CMAKE_CURRENT_SOURCE_DIR}/basis.c
  ${CMAKE_CURRENT_SOURCE_DIR}/quadrature.c
  ${CMAKE_CURRENT_SOURCE_DIR}/dual.c
  ${CMAKE_CURRENT_SOURCE_DIR}/linalg.c
  ${CMAKE_CURRENT_SOURCE_DIR}/geometry.c
  ${CMAKE_CURRENT_SOURCE_DIR}/parallel.c
  ${CMAKE_CURRENT_SOURCE_DIR}/recon_plan.c
  ${CMAKE_CURRENT_SOURCE_DIR}/recon_sum.c
  ${CMAKE_CURRENT_SOURCE_DIR}/recon_sum_avx2.c
  ${CMAKE_CURRENT_SOURCE_DIR}/reconstruct.c
  ${CMAKE_CURRENT_SOURCE_DIR}/reconstruct_stream.c
  ${CMAKE_CURRENT_SOURCE_DIR}/source.c
  ${CMAKE_CURRENT_SOURCE_DIR}/source_planar.c
  ${CMAKE_CURRENT_SOURCE_DIR}/source_disk.c
  ${CMAKE_CURRENT_SOURCE_DIR}/source_rect.c
  ${CMAKE_CURRENT_SOURCE_DIR}/source_lightfield.c
  ${CMAKE_CURRENT_SOURCE_DIR}/slice.c
  ${CMAKE_CURRENT_SOURCE_DIR}/integrate.c
  ${CMAKE_CURRENT_SOURCE_DIR}/image_interp.c
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_lines.c
  ${CMAKE_CURRENT_SOURCE_DIR}/separable.c
  ${CMAKE_CURRENT_SOURCE_DIR}/forward_setup.c
  ${CMAKE_CURRENT_SOURCE_DIR}/forward_point.c
  ${CMAKE_CURRENT_SOURCE_DIR}/forward.c
  ${CMAKE_CURRENT_SOURCE_DIR}/groundtruth.c
  ${CMAKE_CURRENT_SOURCE_DIR}/groundtruth_emitter.c
  ${CMAKE_CURRENT_SOURCE_DIR}/groundtruth_filter.c
)
# The reconstruction and image-interpolation kernels are loops over pixel rows; GCC vectorises loops at -O2 only
# under its "very cheap" cost model, which leaves them scalar (about 2× slower).
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/reconstruct.c ${CMAKE_CURRENT_SOURCE_DIR}/recon_sum.c
    ${CMAKE_CURRENT_SOURCE_DIR}/image_interp.c TARGET_DIRECTORY filtercam
    PROPERTIES COMPILE_OPTIONS "-ftree-loop-vectorize;-fvect-cost-model=dynamic")
endif()
