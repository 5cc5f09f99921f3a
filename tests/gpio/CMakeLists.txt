# SPDX-License-Identifier: MIT
# GPIO tests for BOTH libgpiod generations: the host's gpio sources built once against each (the system's libgpiod
# and libgpiod 2 from the gpiod sdist, cmake/Gpiod2Sdist.cmake), every role run against the umockdev fake chip.
include(${PROJECT_SOURCE_DIR}/cmake/Gpiod2Sdist.cmake)

function(fc_gpio_variant gen gpiod)
  add_library(fcgpio_${gen} STATIC ${FILTERCAM_GPIO_COMMON} ${PROJECT_SOURCE_DIR}/host/src/gpio/gpio_${gen}.c
              ${PROJECT_SOURCE_DIR}/host/src/result.c ${PROJECT_SOURCE_DIR}/host/src/errmsg.c)
  target_include_directories(fcgpio_${gen} PUBLIC ${PROJECT_SOURCE_DIR}/host/include PRIVATE ${PROJECT_SOURCE_DIR}/host/src)
  target_link_libraries(fcgpio_${gen} PUBLIC ${gpiod})
  filtercam_warnings(fcgpio_${gen})
  add_executable(test_gpio_roles_${gen} ${CMAKE_CURRENT_SOURCE_DIR}/test_gpio_roles.c)
  target_link_libraries(test_gpio_roles_${gen} PRIVATE fcgpio_${gen})
  target_include_directories(test_gpio_roles_${gen} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common
                             ${PROJECT_SOURCE_DIR}/protocol/include)
  filtercam_warnings(test_gpio_roles_${gen})
  add_test(NAME gpio.roles_${gen}
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/sim/umockdev/run_gpio.py -- $<TARGET_FILE:test_gpio_roles_${gen}>)
  set_tests_properties(gpio.roles_${gen} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endfunction()

# A generation that cannot be built here reports itself skipped, with the reason.
function(fc_gpio_unavailable gen why)
  add_test(NAME gpio.roles_${gen} COMMAND sh -c "echo '${why}'; exit 77")
  set_tests_properties(gpio.roles_${gen} PROPERTIES SKIP_RETURN_CODE 77)
endfunction()

if(LIBGPIOD_VERSION VERSION_LESS 2)
  fc_gpio_variant(v1 PkgConfig::LIBGPIOD)
  if(TARGET gpiod2_sdist)
    fc_gpio_variant(v2 gpiod2_sdist)
  else()
    fc_gpio_unavailable(v2 "libgpiod 2 not built: run scripts/fetch-gpiod-sdist.sh, then reconfigure")
  endif()
else()
  fc_gpio_variant(v2 PkgConfig::LIBGPIOD)
  fc_gpio_unavailable(v1 "the system's libgpiod is ${LIBGPIOD_VERSION}: the v1 API (libgpiod 1.6) is not installed")
endif()

add_executable(test_gpio_match ${CMAKE_CURRENT_SOURCE_DIR}/test_gpio_match.c)
target_link_libraries(test_gpio_match PRIVATE filtercam)
target_include_directories(test_gpio_match PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
filtercam_warnings(test_gpio_match)
add_test(NAME gpio.match COMMAND test_gpio_match)
