# node-sim: the firmware on the simulation HAL. marg_node_rig is the same assembly as a
# library, for the firmware-in-simulation tests.
add_library(marg_node_rig STATIC rig.cpp)
target_include_directories(marg_node_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(marg_node_rig PUBLIC marg_app marg_proto marg_sim_replay marg_sim_chips marg_sim_bus
  marg_drv_lsm6dsox marg_drv_lis3mdl marg_drv_icm20948 marg_drv_ak09916 marg_formats PRIVATE marg_warnings)

# The rig over the fixed-core application (tests/qemu's host reference for the no-FPU images).
add_library(marg_node_rig_fixed STATIC EXCLUDE_FROM_ALL rig.cpp)
target_include_directories(marg_node_rig_fixed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(marg_node_rig_fixed PUBLIC marg_app_fixed marg_proto marg_sim_replay marg_sim_chips marg_sim_bus
  marg_drv_lsm6dsox marg_drv_lis3mdl marg_drv_icm20948 marg_drv_ak09916 marg_formats PRIVATE marg_warnings)

# The output links (serial/pty/file via hal/linux's termios sink, TCP) are node-sim's only.
add_executable(node-sim node_sim.cpp link.cpp)
target_link_libraries(node-sim PRIVATE marg_node_rig marg_hal_linux marg_warnings)

# marg-soak: the same assembly for hours of simulated time with random faults (tools/soak;
# ctest runs 10 simulated minutes, label soak).
add_executable(marg-soak soak.cpp)
target_link_libraries(marg-soak PRIVATE marg_node_rig marg_scenario marg_warnings)
