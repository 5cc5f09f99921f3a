# SPDX-License-Identifier: MIT
# C tests of the HDR area (merge, bracket, response) against the tests' seeded sensor model. fc_area_test serves
# tests/calib too: test `name`.c of the calling folder, named AREA.name in ctest.
function(fc_area_test area name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(${name} PRIVATE filtercam)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
  filtercam_warnings(${name})
  add_test(NAME ${area}.${name} COMMAND ${name})
endfunction()

fc_area_test(hdr test_hdr_merge)
fc_area_test(hdr test_hdr_bracket)
fc_area_test(hdr test_hdr_response)
fc_area_test(hdr test_hdr_sim_sensor)
