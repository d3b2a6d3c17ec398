# marg_hal_linux: i2c-dev, libgpiod v1.6, termios and file backends of the HAL, one file per
# interface it implements (hal/include/hal/X.hpp ↔ include/hal/linux/X.hpp, src/X.cpp), with
# every system call behind hal::lnx::Sys so the tests can drive them through a fake.
add_library(marg_hal_linux STATIC src/i2c.cpp src/clock.cpp src/data_ready.cpp src/byte_sink.cpp
  src/byte_source.cpp src/storage.cpp src/real_sys.cpp)
target_include_directories(marg_hal_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_hal_linux PUBLIC marg_hal PkgConfig::GPIOD PRIVATE marg_warnings)
