# The Black Pill board code (hal/cortexm/stm32f411, compiled for the host through the MMIO
# seam) against the register-level STM32F411 models of sim/f411: the register sequences of
# RM0383, error paths, and the node end to end on the board HAL. Label `board`.
marg_add_test(test_board_f411 board_test.cpp flash_iwdg_test.cpp node_board_test.cpp)
target_link_libraries(test_board_f411 PRIVATE marg_sim_f411 marg_sim_chips marg_app
  marg_drv_lsm6dsox marg_drv_lis3mdl)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${CMAKE_CURRENT_BINARY_DIR}/board_labels.cmake")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/board_labels.cmake
  "foreach(t IN LISTS test_board_f411_TESTS)\n  set_tests_properties(\${t} PROPERTIES LABELS board)\nendforeach()\n")
