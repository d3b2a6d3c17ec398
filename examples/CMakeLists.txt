# Tests (label `package`) that use examples/consumer the way another project would:
#   package.installed  `cmake --install` this build into a temporary prefix, then configure,
#                      build and run the consumer against it with find_package(marg CONFIG)
#   package.core_only  the consumer with FetchContent(SOURCE_DIR this tree), marg::core only,
#                      with zlib, pkg-config (libgpiod), GoogleTest and Benchmark made
#                      unfindable: the core builds with Eigen and a compiler alone
# Release build only (the sanitizer build would only repeat them).
if(MARG_SANITIZE OR NOT MARG_INSTALL)
  return()
endif()
set(MARG_PKG_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/package-tests)
set(common -DMARG_PKG_TEST_DIR=${MARG_PKG_TEST_DIR} -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DCXX=${CMAKE_CXX_COMPILER} -DGENERATOR=${CMAKE_GENERATOR} -DRECORDING=${PROJECT_SOURCE_DIR}/tests/data/broad_01_first70s.csv.gz)
add_test(NAME package.installed COMMAND ${CMAKE_COMMAND} ${common} -DMODE=installed
         -DMARG_BUILD_DIR=${PROJECT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake)
add_test(NAME package.core_only COMMAND ${CMAKE_COMMAND} ${common} -DMODE=core_only
         -DMARG_SOURCE=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake)
set_tests_properties(package.installed package.core_only PROPERTIES LABELS package TIMEOUT 300)
