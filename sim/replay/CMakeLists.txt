# marg_sim_replay: recording → chip models (host code; uses marg_formats' reader).
add_library(marg_sim_replay STATIC src/replay_source.cpp)
target_include_directories(marg_sim_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_sim_replay PUBLIC marg_sim_chips marg_formats PRIVATE marg_warnings)
