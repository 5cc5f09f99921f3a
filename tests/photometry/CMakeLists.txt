# SPDX-License-Identifier: MIT
# C tests of photometry out of a light field (photometry.h). The Rust program in tm25_reader/ belongs to the
# Python tests (test_photometry_files.py), which build it with cargo.
add_executable(test_photometry ${CMAKE_CURRENT_SOURCE_DIR}/test_photometry.c)
target_link_libraries(test_photometry PRIVATE filtercam)
target_include_directories(test_photometry PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
filtercam_warnings(test_photometry)
add_test(NAME photometry.test_photometry COMMAND test_photometry)
