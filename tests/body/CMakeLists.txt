# Body tracking (ctest label body): ISB joint angles, OpenSim .sto, body config, the
# upper-limb scenario and the marg-body pipeline.
# Debug and sanitizer builds run the filter and the scenario generator ~50x slower: there
# the shared capture is shorter and sampled at 100 Hz (release: 20 s of movement at 200 Hz),
# and the hinge-axis tests use one seed and 200-400 samples (release: three seeds, 1,000).
if(MARG_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(body_motion_s 8)
  set(body_fc_motion_s 2)
  set(body_rate_hz 100)
  set(body_slow_build 1)
else()
  set(body_motion_s 20)
  set(body_fc_motion_s 4)
  set(body_rate_hz 200)
  set(body_slow_build 0)
endif()
add_executable(test_body test_isb.cpp test_sto.cpp test_config.cpp test_pipeline.cpp test_hinge.cpp test_live_view.cpp)
# marg_recv_body: marg-recv --body's page view (test_live_view.cpp), on BodyFunctional's capture.
target_link_libraries(test_body PRIVATE marg_body_lib marg_recv_body GTest::gtest_main marg_warnings)
target_compile_definitions(test_body PRIVATE MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
                           MARG_BODY_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}"
                           MARG_BODY_TEST_MOTION_S=${body_motion_s} MARG_BODY_TEST_RATE_HZ=${body_rate_hz}
                           MARG_BODY_TEST_FC_MOTION_S=${body_fc_motion_s}
                           MARG_BODY_SLOW_BUILD=${body_slow_build})
set_target_properties(test_body PROPERTIES UNITY_BUILD ${MARG_UNITY_TESTS} UNITY_BUILD_BATCH_SIZE 0)  # tests/CMakeLists.txt
gtest_discover_tests(test_body DISCOVERY_TIMEOUT 60 PROPERTIES LABELS body FIXTURES_REQUIRED body_ulr)
# The clock maps alone (marg_body_clock): no scenario, no filter.
add_executable(test_body_clock test_clock.cpp)
target_link_libraries(test_body_clock PRIVATE marg_body_clock GTest::gtest_main marg_warnings)
target_compile_definitions(test_body_clock PRIVATE MARG_BODY_SLOW_BUILD=${body_slow_build})
gtest_discover_tests(test_body_clock DISCOVERY_TIMEOUT 60 PROPERTIES LABELS body)
# The capture the BodyPipeline tests share, written once per run.
add_test(NAME body_scenario_fixture
  COMMAND marg-scenario --name upper-limb-reach --seed 3 --duration ${body_motion_s} --rate ${body_rate_hz}
          --out ${CMAKE_CURRENT_BINARY_DIR}/ulr)
set_tests_properties(body_scenario_fixture PROPERTIES LABELS body FIXTURES_SETUP body_ulr)
# The functional-calibration capture (BodyFunctional.*): three elbow flexions after the pose,
# the pose held with the upper arm turned 15° about its long axis.
add_test(NAME body_scenario_fixture_fc
  COMMAND marg-scenario --name upper-limb-reach --seed 2 --duration ${body_fc_motion_s} --rate ${body_rate_hz}
          --calib-flexions 3 --pose-axial-error 15 --out ${CMAKE_CURRENT_BINARY_DIR}/ulr_fc)
set_tests_properties(body_scenario_fixture_fc PROPERTIES LABELS body FIXTURES_SETUP body_ulr)  # one fixture, two setup tests
# A functional step refused through marg-body: exit 3 and the reason.
add_test(NAME body_cli_functional_refused
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-body>;--config;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/body.json;--out;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/refused;--min-flexion;150;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/node1.csv;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/node2.csv;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/node3.csv;${CMAKE_CURRENT_BINARY_DIR}/ulr_fc/node4.csv"
          -DRC=3 "-DREGEX=calibration: functional, joint elbow_r: too little flexion in the window 4.00 … 11.50 s: [0-9.]+° seen, need 150.0°"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
set_tests_properties(body_cli_functional_refused PROPERTIES LABELS body FIXTURES_REQUIRED body_ulr)

add_test(NAME body_cli_scenario_body_eval
  COMMAND ${CMAKE_COMMAND} -DSCENARIO=$<TARGET_FILE:marg-scenario> -DBODY=$<TARGET_FILE:marg-body>
          -DEVAL=$<TARGET_FILE:marg-eval> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/cli_run
          -DMOTION=${body_motion_s} -DRATE=${body_rate_hz}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_run.cmake)
# Refusals: the exit status (1 a data error, 2 a usage error) and the message, both checked.
add_test(NAME body_cli_config_error
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-body>;--config;${CMAKE_CURRENT_SOURCE_DIR}/data/bad_body.json;--out;x;node1.csv"
          -DRC=1 "-DREGEX=bad_body.json:7: joint \"elbow\": no segment \"forarm\""
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
add_test(NAME body_cli_joints_usage
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-eval>;--joints;x.csv" -DRC=2
          "-DREGEX=--joints and --truth go together" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
add_test(NAME body_cli_forearm_dipole_usage
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-scenario>;--name;upper-limb-reach;--seed;1;--forearm-dipole;0;--out;x"
          -DRC=2 "-DREGEX=--forearm-dipole M" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
add_test(NAME body_cli_heading_window_usage
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-body>;--config;b.json;--out;x;--heading-correction;--heading-window;0;node1.csv"
          -DRC=2 "-DREGEX=--heading-window S" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
add_test(NAME body_cli_gait_knee_usage
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-scenario>;--name;gait-knee;--seed;1;--pose-axial-error;10;--out;x"
          -DRC=2 "-DREGEX=gait-knee takes none of --pose-axial-error" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
set_tests_properties(body_cli_gait_knee_usage PROPERTIES LABELS body)
set_tests_properties(body_cli_scenario_body_eval body_cli_config_error body_cli_joints_usage
                     body_cli_forearm_dipole_usage body_cli_heading_window_usage PROPERTIES LABELS body)
