# A project of someone else's that uses the marg components. Two ways in:
#   installed:   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/marg/is/installed
#   from source: cmake -S . -B build -DMARG_FETCH=ON [-DMARG_SOURCE_DIR=/path/to/marg-node]
#                (FetchContent; with MARG_SOURCE_DIR unset it downloads MARG_GIT_URL)
cmake_minimum_required(VERSION 3.22)
project(marg_consumer LANGUAGES CXX)

option(MARG_FETCH "Build marg from source with FetchContent instead of find_package" OFF)
option(MARG_CONSUMER_CORE_ONLY "Use marg::core only (no formats/proto)" OFF)

if(MARG_FETCH)
  include(FetchContent)
  set(MARG_SOURCE_DIR "" CACHE PATH "A local marg-node checkout (empty: fetch MARG_GIT_URL)")
  set(MARG_GIT_URL "https://example.invalid/marg-node.git" CACHE STRING "marg-node repository")
  if(MARG_SOURCE_DIR)
    FetchContent_Declare(marg SOURCE_DIR ${MARG_SOURCE_DIR})
  else()
    FetchContent_Declare(marg GIT_REPOSITORY ${MARG_GIT_URL} GIT_TAG main)
  endif()
  # As a subproject, marg builds only its firmware libraries unless asked for more.
  if(NOT MARG_CONSUMER_CORE_ONLY)
    set(MARG_FORMATS ON CACHE BOOL "")
  endif()
  FetchContent_MakeAvailable(marg)
elseif(MARG_CONSUMER_CORE_ONLY)
  find_package(marg 0.1 CONFIG REQUIRED COMPONENTS core)
else()
  find_package(marg 0.1 CONFIG REQUIRED COMPONENTS core formats proto drivers hal)
endif()

add_executable(core_demo core_demo.cpp)
target_link_libraries(core_demo PRIVATE marg::core)

if(NOT MARG_CONSUMER_CORE_ONLY)
  add_executable(recording_demo recording_demo.cpp)
  target_link_libraries(recording_demo PRIVATE marg::core marg::formats marg::proto)
  add_executable(driver_demo driver_demo.cpp)
  target_link_libraries(driver_demo PRIVATE marg::drivers marg::hal)
endif()
