# SPDX-License-Identifier: MIT
# The device layer: controller client (sessions, requests, events, reconnection), event queue, clock mapping.
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/evqueue.c
  ${CMAKE_CURRENT_SOURCE_DIR}/clocksync.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_request.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_emit.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_io.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_session.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_wait.c
  ${CMAKE_CURRENT_SOURCE_DIR}/gantry_cmds.c
  ${CMAKE_CURRENT_SOURCE_DIR}/safety.c
)
