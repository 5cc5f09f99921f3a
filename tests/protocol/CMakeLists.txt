# SPDX-License-Identifier: MIT
# C tests of the protocol codec (fcproto), the shared vectors and the USB descriptors.
set(FCP_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../../protocol)

include(${FCP_ROOT}/tools/tools.cmake) # fcproto_fill, fcp_vectors

function(fcp_test name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c ${ARGN})
  target_link_libraries(${name} PRIVATE fcproto fcproto_fill)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../common)
  filtercam_warnings(${name})
  add_test(NAME protocol.${name} COMMAND ${name} ${FCP_ROOT}/vectors)
endfunction()

fcp_test(test_crc)
fcp_test(test_frame)
fcp_test(test_stream)
fcp_test(test_messages)
fcp_test(test_reliability)
fcp_test(test_codes)
fcp_test(test_usb)

# The vectors: generated from the codec by fcp_vectors; a test fails if the committed files are stale.
add_test(NAME protocol.vectors_current COMMAND fcp_vectors check ${FCP_ROOT}/vectors)
fcp_test(test_vectors)

# PROTOCOL.md's generated tables and the Python message classes must match the .def tables.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME protocol.doc_tables_current COMMAND Python3::Interpreter ${FCP_ROOT}/tools/fcpgen.py --check)
endif()
