# The command channel (docs/protocol.md section 11), ctest label `commands`: the codec, the
# node's handler in simulation (every command, bad input, random downlink), and end to end
# node-sim ↔ socat pty ↔ marg-ctl.
add_executable(test_commands command_codec_test.cpp node_commands_test.cpp)
target_link_libraries(test_commands PRIVATE GTest::gtest_main marg_warnings marg_proto marg_node_rig marg_scenario
  marg_drv_lsm6dsox marg_drv_lis3mdl marg_drv_icm20948 marg_drv_ak09916)
target_compile_definitions(test_commands PRIVATE MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
set_target_properties(test_commands PROPERTIES UNITY_BUILD ${MARG_UNITY_TESTS} UNITY_BUILD_BATCH_SIZE 0)  # tests/CMakeLists.txt
gtest_discover_tests(test_commands DISCOVERY_TIMEOUT 60 PROPERTIES LABELS commands)

add_test(NAME commands_e2e_pty COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e_pty_commands.sh)
set_tests_properties(commands_e2e_pty PROPERTIES LABELS "commands;e2e" TIMEOUT 120
  ENVIRONMENT "NODE_SIM=$<TARGET_FILE:node-sim>;MARG_CTL=$<TARGET_FILE:marg-ctl>;RECORDING=${CMAKE_SOURCE_DIR}/tests/data/broad_01_first70s.csv.gz")

# The guided calibration through the node's commands on chips with known errors (the checks
# are in check_calibration.py).
add_test(NAME commands_e2e_calibration COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e_calibration.sh)
set_tests_properties(commands_e2e_calibration PROPERTIES LABELS "commands;calib" TIMEOUT 300
  ENVIRONMENT "NODE_SIM=$<TARGET_FILE:node-sim>;MARG_SCENARIO=$<TARGET_FILE:marg-scenario>;MARG_EVAL=$<TARGET_FILE:marg-eval>")

# Through the QEMU image's UART RX, and a restart as a second QEMU run on the storage file the
# first wrote (needs the qemu fixtures of tests/qemu: the arm images and the binary recordings).
# Deterministic: the image holds its replay until the host's input has arrived (--await-downlink).
# (tests/qemu is configured after this folder: the same tool checks and default tree here.)
find_program(MARG_ARM_CXX arm-none-eabi-g++)
find_program(MARG_QEMU_ARM qemu-system-arm)
# Not in the sanitizer build, which has no QEMU fixtures (tests/qemu/CMakeLists.txt).
if(MARG_ARM_CXX AND MARG_QEMU_ARM AND NOT MARG_SANITIZE)
  set(_arm_dir ${CMAKE_SOURCE_DIR}/build/arm)
  if(DEFINED MARG_ARM_BUILD_DIR)
    set(_arm_dir ${MARG_ARM_BUILD_DIR})
  endif()
  add_test(NAME commands_qemu_uart_rx COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/qemu_commands.sh)
  set_tests_properties(commands_qemu_uart_rx PROPERTIES LABELS "commands;qemu" TIMEOUT 180
    FIXTURES_REQUIRED "qemu_images;qemu_data"
    ENVIRONMENT "MARG_ARM_BUILD_DIR=${_arm_dir};MARG_QEMU_WORK=${CMAKE_BINARY_DIR}/tests/qemu/work")
  # `cal mag` on the micro:bit image (the M0): a tumble on a magnetometer with hard and soft
  # iron, fitted on the node in slices; a half tumble refused (qemu_commands.sh mag).
  add_test(NAME commands_qemu_microbit_cal_mag COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/qemu_commands.sh mag)
  set_tests_properties(commands_qemu_microbit_cal_mag PROPERTIES LABELS "commands;calib;qemu" TIMEOUT 180
    FIXTURES_REQUIRED "qemu_images;qemu_data"
    ENVIRONMENT "MARG_ARM_BUILD_DIR=${_arm_dir};MARG_QEMU_WORK=${CMAKE_BINARY_DIR}/tests/qemu/work/mag;MARG_SCENARIO=$<TARGET_FILE:marg-scenario>;MARG_QEMU_REF=$<TARGET_FILE:marg-qemu-ref>")
endif()
