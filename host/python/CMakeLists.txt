# SPDX-License-Identifier: MIT
# The nanobind extension filtercam._core and its type stubs; built by scikit-build-core from pyproject.toml.
find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_core NB_STATIC
  bindings/module.cpp
  bindings/protocol.cpp
  bindings/optics_basis.cpp
  bindings/optics_reconstruct.cpp
  bindings/optics_forward.cpp
  bindings/gantry.cpp
  bindings/result.cpp
  bindings/hdr.cpp
  bindings/calib_run.cpp
  bindings/camera.cpp
  bindings/photometry.cpp
  bindings/exr.cpp
  bindings/journal.cpp
  bindings/seq.cpp
)
target_link_libraries(_core PRIVATE filtercam filtercam_sim)
target_link_libraries(_core PRIVATE filtercam_camera_sim)  # "sim:" cameras
# stubgen imports filtercam._core from the build tree, so the module must sit in a folder named filtercam
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/filtercam)
install(TARGETS _core LIBRARY DESTINATION filtercam)

nanobind_add_stub(_core_stub MODULE filtercam._core OUTPUT _core.pyi
                  PYTHON_PATH ${CMAKE_CURRENT_BINARY_DIR} DEPENDS _core)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION filtercam)
