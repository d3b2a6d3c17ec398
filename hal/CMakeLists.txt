# marg_hal: the interfaces every world implements (header-only). Backends live in the
# subfolders (linux/, cortexm/), each with its own CMakeLists.txt.
add_library(marg_hal INTERFACE)
target_include_directories(marg_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

if(MARG_HAL_LINUX)
  marg_add_subdirs()
else()
  marg_add_subdirs(EXCLUDE linux)
endif()
