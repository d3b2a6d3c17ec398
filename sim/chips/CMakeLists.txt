# marg_sim_chips: register-level chip models on the virtual bus. The register maps are the
# drivers' *_registers.hpp (one transcription of each datasheet table, used on both sides).
file(GLOB MARG_SIM_CHIP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(marg_sim_chips STATIC ${MARG_SIM_CHIP_SOURCES})
target_include_directories(marg_sim_chips PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_sim_chips PUBLIC marg_sim_bus marg_driver_common
  marg_drv_lsm6dsox marg_drv_lis3mdl marg_drv_icm20948 marg_drv_ak09916 PRIVATE marg_calib marg_warnings)
