# SPDX-License-Identifier: MIT
# C tests of the optics area (bases, duals, forward model, reconstruction). Add yours with fc_optics_test(name).
function(fc_optics_test name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(${name} PRIVATE filtercam)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/host/src ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/common)
  filtercam_warnings(${name})
  add_test(NAME optics.${name} COMMAND ${name})
endfunction()

fc_optics_test(test_basis)
fc_optics_test(test_dual)
fc_optics_test(test_reconstruct)
fc_optics_test(test_recon_approx)
fc_optics_test(test_recon_variance)
fc_optics_test(test_forward_sources)
fc_optics_test(test_forward_groundtruth)
fc_optics_test(test_recon_forward)
fc_optics_test(test_forward_linearity)
fc_optics_test(test_forward_aliasing)
fc_optics_test(test_recon_stream)
fc_optics_test(test_recon_sum)
fc_optics_test(test_forward_fast)
fc_optics_test(test_separable)
# The long sweeps against ground truth: the integration tier (`ctest -LE integration` leaves them out).
set_tests_properties(optics.test_reconstruct optics.test_forward_groundtruth optics.test_recon_forward
                     optics.test_forward_linearity optics.test_forward_aliasing optics.test_forward_fast
                     PROPERTIES LABELS integration)
fc_optics_test(test_recon_bound)
fc_optics_test(test_recon_nan_rows)
