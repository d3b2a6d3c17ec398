# Calibration computations and the A/B record (ctest label calib).
add_executable(test_calib mag_test.cpp gyro_acc_test.cpp ab_store_test.cpp)
target_link_libraries(test_calib PRIVATE GTest::gtest_main marg_warnings marg_calib marg_app)
target_compile_definitions(test_calib PRIVATE MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
  MARG_BROAD_DIR="${MARG_BROAD_DIR}")
gtest_discover_tests(test_calib DISCOVERY_TIMEOUT 60 PROPERTIES LABELS calib)
