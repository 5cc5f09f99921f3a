# SPDX-License-Identifier: MIT
# Host tests of the firmware core: the core compiled natively against the test HAL (thal.c: virtual clock, step
# log, switch and flash models) and a minimal host (tdev.c). check.h is tests/common/check.h.
add_library(fwtest STATIC thal.c tdev.c motion_check.c)
target_link_libraries(fwtest PUBLIC fwcore)
target_include_directories(fwtest PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../common)
filtercam_warnings(fwtest)

set(FW_VECTORS ${CMAKE_CURRENT_SOURCE_DIR}/../../protocol/vectors)
function(fw_test name)
  add_executable(fw_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(fw_${name} PRIVATE fwtest m)
  filtercam_warnings(fw_${name})
  add_test(NAME firmware.${name} COMMAND fw_${name} ${FW_VECTORS})
endfunction()

fw_test(test_profile)
fw_test(test_motion)
fw_test(test_homing)
fw_test(test_safety)
fw_test(test_config)
fw_test(test_dispatch)

# The core may call nothing from the C library but memcpy/memset/memmove (no stdio, no malloc).
add_test(NAME firmware.freestanding
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIB=$<TARGET_FILE:fwcore> -P ${CMAKE_CURRENT_SOURCE_DIR}/freestanding.cmake)
# Long motion-profile sweeps: the integration tier.
set_tests_properties(firmware.test_profile firmware.test_motion PROPERTIES LABELS integration)
