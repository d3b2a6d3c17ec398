# marg_sim_f411: register-level models of the STM32F411 peripherals (RCC, PWR, FLASH, GPIO,
# SYSCFG/EXTI, I2C1, USART1, IWDG, SysTick/NVIC/SCB) and, compiled against them through the
# MMIO seam (MARG_CM_HOST_MODEL), the Black Pill board code itself: hal/cortexm/stm32f411's
# sources, the same files the arm image is built from. Host code (tests/board).
set(MARG_F411_DIR ${CMAKE_SOURCE_DIR}/hal/cortexm/stm32f411)
add_library(marg_sim_f411 STATIC src/machine.cpp
  ${MARG_F411_DIR}/board.cpp ${MARG_F411_DIR}/i2c.cpp ${MARG_F411_DIR}/usart_flash.cpp)
target_include_directories(marg_sim_f411 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${MARG_F411_DIR}
  ${CMAKE_SOURCE_DIR}/hal/cortexm/include)
target_compile_definitions(marg_sim_f411 PUBLIC MARG_CM_HOST_MODEL=1)
target_link_libraries(marg_sim_f411 PUBLIC marg_sim_bus marg_hal PRIVATE marg_warnings)
# The board sources keep the firmware warning set they have in the arm build.
set_source_files_properties(${MARG_F411_DIR}/board.cpp ${MARG_F411_DIR}/i2c.cpp ${MARG_F411_DIR}/usart_flash.cpp
  PROPERTIES COMPILE_OPTIONS "-Wconversion;-Wsign-conversion;-Wdouble-promotion;-Wcast-align;-Wnull-dereference;-fno-exceptions")
