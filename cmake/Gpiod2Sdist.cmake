# SPDX-License-Identifier: MIT
# libgpiod 2 built from the C sources bundled in the PyPI `gpiod` sdist (fetched once by scripts/fetch-gpiod-sdist.sh
# into build/downloads; nothing is downloaded here), so the v2 GPIO backend is tested where the system has 1.6.
# Defines the static library gpiod2_sdist if the sdist is present.
set(FILTERCAM_GPIOD2_SDIST_DIR "${PROJECT_SOURCE_DIR}/build/downloads" CACHE PATH "where the gpiod sdist is")
file(GLOB gpiod2_sdist_archive "${FILTERCAM_GPIOD2_SDIST_DIR}/gpiod-2.*.tar.gz")
if(gpiod2_sdist_archive)
  list(GET gpiod2_sdist_archive 0 gpiod2_sdist_archive)
  get_filename_component(gpiod2_name "${gpiod2_sdist_archive}" NAME)
  string(REGEX REPLACE "\\.tar\\.gz$" "" gpiod2_name "${gpiod2_name}")
  set(gpiod2_root "${CMAKE_BINARY_DIR}/gpiod2-sdist/${gpiod2_name}")
  if(NOT EXISTS "${gpiod2_root}/lib/chip.c")
    file(ARCHIVE_EXTRACT INPUT "${gpiod2_sdist_archive}" DESTINATION "${CMAKE_BINARY_DIR}/gpiod2-sdist")
  endif()
  file(READ "${gpiod2_root}/libgpiod-version.txt" gpiod2_version)
  string(STRIP "${gpiod2_version}" gpiod2_version)
  file(GLOB gpiod2_sources "${gpiod2_root}/lib/*.c")
  add_library(gpiod2_sdist STATIC ${gpiod2_sources})
  target_include_directories(gpiod2_sdist SYSTEM PUBLIC "${gpiod2_root}/include" PRIVATE "${gpiod2_root}/lib")
  target_compile_definitions(gpiod2_sdist PRIVATE _GNU_SOURCE GPIOD_API_VERSION_STR="${gpiod2_version}")
  set_target_properties(gpiod2_sdist PROPERTIES C_EXTENSIONS ON)
  message(STATUS "GPIO tests: libgpiod ${gpiod2_version} from ${gpiod2_sdist_archive}")
else()
  message(STATUS "GPIO tests: no gpiod sdist in ${FILTERCAM_GPIOD2_SDIST_DIR} (scripts/fetch-gpiod-sdist.sh): "
                 "the libgpiod 2 backend test will report itself skipped")
endif()
