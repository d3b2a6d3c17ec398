# marg_formats (exported as marg::formats): the recording reader and writer
# (docs/recording-format.md) and the orientation error metrics. Host code, below the
# simulation, the sim target and the tools that use it; it may use the standard library
# freely. Namespace marg_host.
file(GLOB MARG_FORMATS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(marg_formats STATIC ${MARG_FORMATS_SOURCES})
target_include_directories(marg_formats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_formats PUBLIC marg_core Eigen3::Eigen ZLIB::ZLIB PRIVATE marg_warnings)
# The old name, for branches written before the move (tools/common → formats/).
add_library(marg_host ALIAS marg_formats)
