# Calibration computations, the A/B record, marg-calibrate and the chip-model errors
# (ctest label calib). The BROAD test skips with a message where MARG_BROAD_DIR is absent.
add_executable(test_calib mag_test.cpp gyro_acc_test.cpp ab_store_test.cpp calibrate_tool_test.cpp
  broad_calibration_test.cpp)
target_link_libraries(test_calib PRIVATE GTest::gtest_main marg_warnings marg_calib marg_app
  marg_calibrate_lib marg_scenario)
target_compile_definitions(test_calib PRIVATE MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
  MARG_BROAD_DIR="${MARG_BROAD_DIR}")
gtest_discover_tests(test_calib DISCOVERY_TIMEOUT 60 PROPERTIES LABELS calib)
