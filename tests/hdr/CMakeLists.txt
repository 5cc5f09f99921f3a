# SPDX-License-Identifier: MIT
# C tests of the HDR area (merge, bracket, response) against the tests' seeded sensor model.
function(fc_hdr_test name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(${name} PRIVATE filtercam)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
  filtercam_warnings(${name})
  add_test(NAME hdr.${name} COMMAND ${name})
endfunction()

fc_hdr_test(test_hdr_merge)
fc_hdr_test(test_hdr_bracket)
fc_hdr_test(test_hdr_response)
fc_hdr_test(test_hdr_sim_sensor)
