# SPDX-License-Identifier: MIT
# Reconstruction benchmark in C: the two modes alternated on one plan (bench_reconstruct.py times the rest).
add_executable(bench_recon_modes bench_recon_modes.c)
target_link_libraries(bench_recon_modes PRIVATE filtercam)
filtercam_warnings(bench_recon_modes)
