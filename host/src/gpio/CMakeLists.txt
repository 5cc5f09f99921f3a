# SPDX-License-Identifier: MIT
# GPIO roles over libgpiod: the API generation is chosen from the installed libgpiod's pkg-config version.
pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET GLOBAL libgpiod)
if(LIBGPIOD_VERSION VERSION_LESS 2)
  set(FILTERCAM_GPIO_BACKEND gpio_v1.c CACHE INTERNAL "")
else()
  set(FILTERCAM_GPIO_BACKEND gpio_v2.c CACHE INTERNAL "")
endif()
message(STATUS "GPIO: libgpiod ${LIBGPIOD_VERSION} -> ${FILTERCAM_GPIO_BACKEND}")
set(FILTERCAM_GPIO_COMMON ${CMAKE_CURRENT_SOURCE_DIR}/gpio.c ${CMAKE_CURRENT_SOURCE_DIR}/gpio_wait.c
    ${CMAKE_CURRENT_SOURCE_DIR}/gpio_errors.c CACHE INTERNAL "")
target_sources(filtercam PRIVATE ${FILTERCAM_GPIO_COMMON} ${CMAKE_CURRENT_SOURCE_DIR}/${FILTERCAM_GPIO_BACKEND})
target_link_libraries(filtercam PUBLIC PkgConfig::LIBGPIOD)
