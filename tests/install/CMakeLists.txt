# SPDX-License-Identifier: MIT
# The public API as a user sees it: install the development files, build a C and a C++ program against them only.
if(NOT FILTERCAM_SANITIZE)  # the consumers are plain programs: no sanitizer runtime in their link
  add_test(NAME host.install.consumers
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_installed.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER})
endif()
