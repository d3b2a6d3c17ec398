add_executable(agof-replay agof_replay.cpp)
target_link_libraries(agof-replay PRIVATE marg_formats marg_core marg_warnings)
