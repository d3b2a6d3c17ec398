# Scenario generator: error-model statistics, exact kinematics, determinism, and the CLI.
marg_add_test(sim_scenario_tests
  test_sensor_models.cpp
  test_magnetic.cpp
  test_kinematics.cpp
  test_scenarios.cpp)
target_link_libraries(sim_scenario_tests PRIVATE marg_scenario marg_formats marg_core)
target_compile_definitions(sim_scenario_tests PRIVATE
  MARG_SIM_TEST_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")

# The executable itself: --list, and runs (same seed twice → same bytes, another seed → not).
add_test(NAME sim_scenario_cli_list COMMAND marg-scenario --list)
set_tests_properties(sim_scenario_cli_list PROPERTIES
  PASS_REGULAR_EXPRESSION "static-md.*\n.*slow-rpy.*\n.*fast.*\n.*arm-swing")
add_test(NAME sim_scenario_cli_run
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:marg-scenario>
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/cli_run -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_run.cmake)
add_test(NAME sim_scenario_cli_bad_args COMMAND marg-scenario --name no-such-scenario --seed 1 --out x.csv)
set_tests_properties(sim_scenario_cli_bad_args PROPERTIES WILL_FAIL TRUE)
