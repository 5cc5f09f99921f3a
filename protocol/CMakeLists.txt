# SPDX-License-Identifier: MIT
# fcproto: the one C codec of the gantry protocol (freestanding C11, no allocation, no stdio); used by the
# firmware (cross build), the simulator, libfiltercam and the Python bindings.
add_library(fcproto STATIC
  src/crc.c
  src/frame.c
  src/stream.c
  src/messages.c
  src/codes.c
  src/replay.c
  src/server.c
  src/client.c
  src/version.c
  src/usb_descriptors.c
)
target_include_directories(fcproto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(fcproto PUBLIC c_std_11)
filtercam_warnings(fcproto)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # Freestanding-clean: the codec may only use <stdint.h>, <stddef.h>, <stdbool.h> and memcpy/memmove/memset.
  target_compile_options(fcproto PRIVATE -Wconversion -Wno-sign-conversion -Wvla -Wpedantic)
endif()
