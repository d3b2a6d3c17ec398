# marg_scenario: synthetic recordings with exact truth (trajectories, magnetic disturbances,
# sensor error models) for the evaluation tools and the tests. Host code, not firmware.
file(GLOB MARG_SCENARIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(marg_scenario STATIC ${MARG_SCENARIO_SOURCES})
target_include_directories(marg_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_scenario PUBLIC marg_formats marg_core Eigen3::Eigen PRIVATE marg_warnings)
