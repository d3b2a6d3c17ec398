cmake_minimum_required(VERSION 3.22)
project(marg_node VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MARG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MARG_BUILD_BENCH "Build the Google Benchmark executables" ON)
option(MARG_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(MARG_FUZZ "Build tests/fuzz as libFuzzer binaries (clang; implies MARG_SANITIZE)" OFF)
set(MARG_BROAD_DIR "${CMAKE_SOURCE_DIR}/../shared/data/broad" CACHE PATH
    "Folder with the BROAD trials for the full-data tests (skipped where absent)")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_SOURCE_DIR}/cmake")
include(MargWarnings)
include(MargSubdirs)

# The `arm` preset (toolchain/arm-none-eabi.cmake) builds only the Cortex-M images, from
# firmware/targets/cortexm: none of the host packages, tools or tests below.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_NAME STREQUAL "Generic")  # bare metal, not aarch64 Linux
  include(${CMAKE_SOURCE_DIR}/firmware/targets/cortexm/cortexm.cmake)
  return()
endif()

if(MARG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MARG_FUZZ needs clang (libFuzzer): use the `fuzz` preset")
  endif()
  set(MARG_SANITIZE ON)
  # Coverage feedback for libFuzzer in every library a harness links; -fsanitize=fuzzer (the
  # libFuzzer main) is linked into the harnesses only (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(MARG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
# libgpiod v1.6 (Debian 12) backs hal/linux's data-ready events.
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)

# Order matters only for targets used across folders: HAL first, then drivers, firmware,
# the formats library, the simulation and the host tools.
foreach(area hal drivers firmware formats sim tools)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()

if(MARG_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
