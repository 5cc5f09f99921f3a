# SPDX-License-Identifier: MIT
# Benchmarks, one folder per area; figures are ratios against a baseline measured in the same run.
add_subdirectory(firmware)
add_subdirectory(device)
add_subdirectory(camera)
add_subdirectory(hdr)
add_subdirectory(optics)
