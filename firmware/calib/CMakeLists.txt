# marg_calib: calibration computations (magnetometer ellipsoid fit with direction coverage,
# gyro bias from stillness, accelerometer six-pose fit, mounting alignment) and the A/B
# power-loss-safe record. Firmware code: no heap, no exceptions, fixed memory; the node and
# the host tools (marg-calibrate) link the same library.
file(GLOB MARG_CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(marg_calib STATIC ${MARG_CALIB_SOURCES})
target_include_directories(marg_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_calib PUBLIC marg_hal PRIVATE marg_firmware_warnings)
target_compile_options(marg_calib PRIVATE -fno-exceptions -fno-rtti)
