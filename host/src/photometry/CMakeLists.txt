# SPDX-License-Identifier: MIT
# Photometry out of a light field: flux, near-field illuminance, importance-sampled rays (photometry.h).
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/lf_axis.c
  ${CMAKE_CURRENT_SOURCE_DIR}/lf_flux.c
  ${CMAKE_CURRENT_SOURCE_DIR}/illuminance.c
  ${CMAKE_CURRENT_SOURCE_DIR}/rays.c
)
