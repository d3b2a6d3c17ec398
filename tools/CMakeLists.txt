# The host tools at -O0 in the sanitizer build: their own code is not where the tests spend
# their time (the cores, the simulation and the formats are, at -O1: the top-level
# CMakeLists.txt), and the tools' Eigen- and JSON-heavy files compile faster at -O0.
if(MARG_SANITIZE AND NOT MARG_FUZZ AND CMAKE_BUILD_TYPE STREQUAL "Debug")
  add_compile_options(-O0)
endif()
marg_add_subdirs()
