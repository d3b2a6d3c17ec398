include(GoogleTest)
# Each area has its own folder; a folder's CMakeLists.txt adds its test executables.
function(marg_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main marg_warnings)
  target_compile_definitions(${name} PRIVATE
    MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    MARG_BROAD_DIR="${MARG_BROAD_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# Test programs at -O0 under the sanitizer build (the libraries they test are at -O1 there:
# the top-level CMakeLists.txt).
if(MARG_SANITIZE AND NOT MARG_FUZZ AND CMAKE_BUILD_TYPE STREQUAL "Debug")
  add_compile_options(-O0)
endif()

marg_add_subdirs()
