# SPDX-License-Identifier: MIT
# Scans: the append-only journal that makes them resumable.
find_package(ZLIB REQUIRED)
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/journal.c)
target_link_libraries(filtercam PUBLIC ZLIB::ZLIB)
# The sequencer's core: moves, brackets, frame matching, HDR merge and the writer thread.
target_sources(filtercam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sequencer.c)
