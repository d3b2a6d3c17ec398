# marg-eval: runs the filter cores over recordings and scores them with BROAD's metric.
# marg_eval_lib holds all of it (tests link it); marg-eval is the command-line wrapper.
find_package(Threads REQUIRED)
file(GLOB MARG_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(marg_eval_lib STATIC ${MARG_EVAL_SOURCES})
target_include_directories(marg_eval_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_eval_lib PUBLIC marg_formats marg_core marg_calibrate_lib Threads::Threads ZLIB::ZLIB
                      PRIVATE marg_warnings)

add_executable(marg-eval main.cpp)
target_link_libraries(marg-eval PRIVATE marg_eval_lib marg_warnings)
