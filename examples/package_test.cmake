# cmake -P driver of the `package` tests (examples/CMakeLists.txt says what each MODE checks).
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}")
  endif()
endfunction()

set(work ${MARG_PKG_TEST_DIR}/${MODE})
file(REMOVE_RECURSE ${work})
file(MAKE_DIRECTORY ${work})
# No optimisation: these check that things configure, link and run, not how fast.
set(cfg -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=)

if(MODE STREQUAL "installed")
  run(${CMAKE_COMMAND} --install ${MARG_BUILD_DIR} --prefix ${work}/prefix)
  run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${work}/build ${cfg} -DCMAKE_PREFIX_PATH=${work}/prefix)
  run(${CMAKE_COMMAND} --build ${work}/build)
  run(${work}/build/core_demo)
  run(${work}/build/recording_demo ${RECORDING})
  run(${work}/build/driver_demo)
elseif(MODE STREQUAL "core_only")
  run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${work}/build ${cfg} -DMARG_FETCH=ON
      -DMARG_SOURCE_DIR=${MARG_SOURCE} -DMARG_CONSUMER_CORE_ONLY=ON
      -DFETCHCONTENT_FULLY_DISCONNECTED=ON
      -DCMAKE_DISABLE_FIND_PACKAGE_ZLIB=ON -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON
      -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON
      -DCMAKE_DISABLE_FIND_PACKAGE_pybind11=ON -DCMAKE_DISABLE_FIND_PACKAGE_Python=ON)
  run(${CMAKE_COMMAND} --build ${work}/build --target core_demo)
  run(${work}/build/core_demo)
else()
  message(FATAL_ERROR "MODE must be installed or core_only")
endif()
file(REMOVE_RECURSE ${work})
