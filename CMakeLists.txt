# SPDX-License-Identifier: MIT
# filtercam: one build for the protocol codec, the host library, the simulator, the tests and the Python extension.
# `cmake --preset firmware` sets FILTERCAM_FIRMWARE and a cross toolchain: then only the codec and the firmware are built.
cmake_minimum_required(VERSION 3.25)
project(filtercam VERSION 0.1.0 LANGUAGES C CXX)

option(FILTERCAM_BUILD_TESTS  "Build the C tests (ctest)" ON)
option(FILTERCAM_BUILD_PYTHON "Build the nanobind extension filtercam._core" OFF)
option(FILTERCAM_BUILD_FUZZ   "Build the libFuzzer harnesses (needs clang)" OFF)
option(FILTERCAM_SANITIZE     "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FILTERCAM_FIRMWARE     "Cross-build the STM32F411 firmware instead of the host tree" OFF)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

include(cmake/Warnings.cmake)

if(FILTERCAM_FIRMWARE)
  enable_language(ASM)
  enable_testing()
  add_subdirectory(protocol)
  add_subdirectory(firmware)
  return()
endif()

include(cmake/Sanitizers.cmake)

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(protocol)
add_subdirectory(firmware/core)
add_subdirectory(firmware/usb)
add_subdirectory(host)
add_subdirectory(sim)
if(FILTERCAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FILTERCAM_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
add_subdirectory(bench)
if(FILTERCAM_BUILD_PYTHON)
  add_subdirectory(host/python)
endif()
