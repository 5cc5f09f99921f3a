# SPDX-License-Identifier: MIT
# Helpers shared by the transports and the device layer (below both).
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/monotime.c
  ${CMAKE_CURRENT_SOURCE_DIR}/cpu_features.c
  ${CMAKE_CURRENT_SOURCE_DIR}/big_alloc.c
)
