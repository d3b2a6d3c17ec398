# marg_body_model: the body model alone (the body config parser and the ISB joint-angle
# definitions), so the config's fuzz harness links it without the pipeline.
# marg_body_lib: the body-tracking pipeline on the host (ISB joint angles, OpenSim .sto,
# clock alignment, resampling, segment calibration, the upper-limb scenario);
# marg-body is the offline command over recorded per-node files.
# marg_body_clock (the node-clock maps, offline and online) stands alone: marg-recv links it.
find_package(nlohmann_json 3 REQUIRED)
add_library(marg_body_clock STATIC src/clock.cpp)
target_include_directories(marg_body_clock PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_body_clock PRIVATE marg_warnings)
set(MARG_BODY_MODEL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/config.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/isb.cpp)
add_library(marg_body_model STATIC ${MARG_BODY_MODEL_SOURCES})
target_include_directories(marg_body_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_body_model PUBLIC marg_core Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json marg_warnings)

file(GLOB MARG_BODY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM MARG_BODY_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/clock.cpp ${MARG_BODY_MODEL_SOURCES})
add_library(marg_body_lib STATIC ${MARG_BODY_SOURCES})
target_include_directories(marg_body_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_body_lib PUBLIC marg_body_clock marg_body_model marg_core marg_formats marg_scenario marg_eval_lib
                      Eigen3::Eigen PRIVATE marg_warnings)

add_executable(marg-body main.cpp)
target_link_libraries(marg-body PRIVATE marg_body_lib marg_warnings)
