cmake_minimum_required(VERSION 3.22)
project(marg_node VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Built on its own, everything is on. Added to another project (add_subdirectory or
# FetchContent), only the firmware libraries are: the cores need Eigen and nothing else.
option(MARG_BUILD_TOOLS "Build the host tools, the simulation and the node programs (needs zlib, libgpiod, libsystemd, nlohmann-json)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_BUILD_TESTS "Build the GoogleTest suite (needs MARG_BUILD_TOOLS)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_BUILD_BENCH "Build the Google Benchmark executables (needs MARG_BUILD_TOOLS)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_FORMATS "Build marg::formats, the recording reader/writer and metrics (needs zlib)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_HAL_LINUX "Build the Linux HAL backends (needs libgpiod 1.6)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_BUILD_PYTHON "Build the Python module marg (needs pybind11, Python 3 headers)" ${PROJECT_IS_TOP_LEVEL})
option(MARG_INSTALL "Install the libraries and the CMake package marg" ${PROJECT_IS_TOP_LEVEL})
option(MARG_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(MARG_FUZZ "Build tests/fuzz as libFuzzer binaries (clang; implies MARG_SANITIZE)" OFF)
set(MARG_BROAD_DIR "${PROJECT_SOURCE_DIR}/../shared/data/broad" CACHE PATH
    "Folder with the BROAD trials for the full-data tests (skipped where absent)")
set(MARG_TYREX_DIR "${CMAKE_SOURCE_DIR}/../shared/data/tyrex" CACHE PATH
    "Folder with the TYREX smartphone trials for the full-data tests (skipped where absent; never copied into the repository)")

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(MargWarnings)
include(MargSubdirs)

# The `arm` preset (toolchain/arm-none-eabi.cmake) builds only the Cortex-M images, from
# firmware/targets/cortexm: none of the host packages, tools or tests below.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_NAME STREQUAL "Generic")  # bare metal, not aarch64 Linux
  include(${PROJECT_SOURCE_DIR}/firmware/targets/cortexm/cortexm.cmake)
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
  # The sanitizer build (asan preset): the libraries (cores, drivers, simulation, formats) at
  # -O1, the host tools and the test programs at -O0 (tools/ and tests/CMakeLists.txt). Eigen code at -O0 under ASan runs many times slower
  # and the suite spent most of its time there (figures: docs/session-notes/s5-lead.md); -O1
  # keeps the reports usable (ASan's own advice).
  # The fuzz build sets its own -O1 (CMakePresets.json).
  if(NOT MARG_FUZZ AND CMAKE_BUILD_TYPE STREQUAL "Debug")
    add_compile_options(-O1)
  endif()
endif()

foreach(needs MARG_BUILD_TESTS MARG_BUILD_BENCH)
  if(${needs} AND NOT MARG_BUILD_TOOLS)
    message(FATAL_ERROR "${needs}=ON needs MARG_BUILD_TOOLS=ON")
  endif()
endforeach()
if(MARG_BUILD_PYTHON AND NOT MARG_FORMATS)
  message(FATAL_ERROR "MARG_BUILD_PYTHON=ON needs MARG_FORMATS=ON (the module reads recordings)")
endif()
if(MARG_BUILD_TOOLS AND NOT (MARG_FORMATS AND MARG_HAL_LINUX))
  message(FATAL_ERROR "MARG_BUILD_TOOLS=ON needs MARG_FORMATS=ON and MARG_HAL_LINUX=ON")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
if(MARG_FORMATS)
  find_package(ZLIB REQUIRED)
endif()
if(MARG_HAL_LINUX)
  find_package(PkgConfig REQUIRED)
  # libgpiod v1.6 (Debian 12) backs hal/linux's data-ready events.
  pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)
endif()

# Order matters only for targets used across folders: HAL first, then drivers, firmware,
# the formats library, the simulation and the host tools. hal/linux, firmware/targets, sim/
# and tools/ follow the options above.
set(MARG_AREAS hal drivers firmware)
if(MARG_FORMATS)
  list(APPEND MARG_AREAS formats)
endif()
if(MARG_BUILD_TOOLS)
  list(APPEND MARG_AREAS sim tools)
endif()
foreach(area ${MARG_AREAS})
  add_subdirectory(${area})
endforeach()

include(MargPackage)  # marg::* aliases; install + export when MARG_INSTALL

if(MARG_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(examples)
endif()
if(MARG_BUILD_PYTHON)  # after enable_testing(): it adds the python tests
  add_subdirectory(python)
endif()
