# The Python module `marg` (pybind11 from Debian's pybind11-dev) and its tests (label python).
# The interpreter is MARG_PYTHON (default Debian's /usr/bin/python3, the one python3-numpy
# serves; a pyenv or venv python earlier in PATH would not see Debian's numpy).
if(EXISTS /usr/bin/python3)
  set(MARG_PYTHON_DEFAULT /usr/bin/python3)
else()
  set(MARG_PYTHON_DEFAULT python3)
endif()
set(MARG_PYTHON ${MARG_PYTHON_DEFAULT} CACHE FILEPATH "Python interpreter the module is built for")
set(Python_EXECUTABLE ${MARG_PYTHON})
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

# NO_EXTRAS: no LTO (the cores are a static library built without it; it only cost link time).
pybind11_add_module(marg_python MODULE NO_EXTRAS src/marg_module.cpp)
set_target_properties(marg_python PROPERTIES OUTPUT_NAME marg LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/module)
target_link_libraries(marg_python PRIVATE marg_core marg_formats marg_warnings)
# The static libraries end up in a shared object.
set_target_properties(marg_core marg_formats PROPERTIES POSITION_INDEPENDENT_CODE ON)

# `cmake --install <build> --component python` puts the module in this interpreter's user
# site (or MARG_PYTHON_DEST). Not part of a plain `cmake --install`.
execute_process(COMMAND ${Python_EXECUTABLE} -m site --user-site OUTPUT_VARIABLE MARG_USER_SITE
                OUTPUT_STRIP_TRAILING_WHITESPACE)
set(MARG_PYTHON_DEST ${MARG_USER_SITE} CACHE PATH "Where --component python installs the module")
install(TARGETS marg_python LIBRARY DESTINATION ${MARG_PYTHON_DEST} COMPONENT python EXCLUDE_FROM_ALL)

if(MARG_BUILD_TESTS)
  # The C++ side of the comparison: marg-eval's own code (marg_eval_lib) over a recording.
  add_executable(marg-py-ref tests/py_ref.cpp)
  target_link_libraries(marg-py-ref PRIVATE marg_eval_lib marg_warnings)
  target_include_directories(marg-py-ref PRIVATE src)  # batch.hpp: the module's loop, for the benchmark
  add_test(NAME python.pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}/module;MARG_PY_REF=$<TARGET_FILE:marg-py-ref>;MARG_EVAL=$<TARGET_FILE:marg-eval>;MARG_TEST_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data;MARG_PY_EXAMPLES=${PROJECT_SOURCE_DIR}/examples/python")
endif()
