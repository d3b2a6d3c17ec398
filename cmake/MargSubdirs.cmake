# marg_add_subdirs(): add every direct subfolder that has a CMakeLists.txt, so each area
# (a driver, a tool, a chip model) owns its own build file and nobody edits a shared list.
# marg_add_subdirs(EXCLUDE a b) leaves those subfolders out (options switch them off).
function(marg_add_subdirs)
  cmake_parse_arguments(ARG "" "" "EXCLUDE" ${ARGN})
  file(GLOB children LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child ${children})
    get_filename_component(base ${child} NAME)
    if(base IN_LIST ARG_EXCLUDE)
      continue()
    endif()
    if(IS_DIRECTORY ${child} AND EXISTS ${child}/CMakeLists.txt)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()
