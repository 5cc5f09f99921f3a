# SPDX-License-Identifier: MIT
# Camera calibration: the noise model's maps, fitted from dark and flat frames, applied to frames.
target_sources(filtercam PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/calib.c
  ${CMAKE_CURRENT_SOURCE_DIR}/calib_fit.c
  ${CMAKE_CURRENT_SOURCE_DIR}/calib_io.c
  ${CMAKE_CURRENT_SOURCE_DIR}/calib_run.c
)
