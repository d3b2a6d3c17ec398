# The components other projects use, under one name scheme in every way of consuming them:
#   marg::core      firmware/core      the filter cores (AGOF float and fixed, GDA, FQA, KF); Eigen only
#   marg::proto     firmware/proto     frames, COBS, CRC-16 (and the command codec)
#   marg::hal       hal/include        the HAL interfaces (header-only)
#   marg::drivers   drivers/           every chip driver (marg::drv_<chip> one at a time)
#   marg::app       firmware/app       the node application over the HAL
#   marg::calib     firmware/calib     calibration fits and the A/B record (marg::app links it)
#   marg::formats   formats/           recording reader/writer, error metrics (zlib)
#   marg::hal_linux hal/linux          i2c-dev, libgpiod, termios, file backends
# add_subdirectory/FetchContent get them as ALIAS targets; `cmake --install` exports them
# for find_package(marg CONFIG [COMPONENTS ...]). Headers install under include/marg_node/
# with the include names the sources use ("marg/agof.hpp", "proto/frame.hpp", "hal/i2c.hpp").
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(MARG_INCLUDE_SUBDIR marg_node)
set(MARG_DRIVER_TARGETS marg_driver_common marg_drv_lsm6dsox marg_drv_lis3mdl marg_drv_icm20948 marg_drv_ak09916)
add_library(marg_drivers INTERFACE)
target_link_libraries(marg_drivers INTERFACE ${MARG_DRIVER_TARGETS})

# target → exported name (without marg::)
set(MARG_PACKAGE_TARGETS
  marg_core:core marg_proto:proto marg_hal:hal marg_drivers:drivers marg_app:app marg_calib:calib
  marg_driver_common:driver_common marg_drv_lsm6dsox:drv_lsm6dsox marg_drv_lis3mdl:drv_lis3mdl
  marg_drv_icm20948:drv_icm20948 marg_drv_ak09916:drv_ak09916
  marg_warnings:detail_warnings marg_firmware_warnings:detail_firmware_warnings)
if(MARG_FORMATS)
  list(APPEND MARG_PACKAGE_TARGETS marg_formats:formats)
endif()
if(MARG_HAL_LINUX)
  list(APPEND MARG_PACKAGE_TARGETS marg_hal_linux:hal_linux)
endif()

set(MARG_EXPORTED)
foreach(pair ${MARG_PACKAGE_TARGETS})
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 tgt)
  list(GET pair 1 name)
  list(APPEND MARG_EXPORTED ${tgt})
  set_target_properties(${tgt} PROPERTIES EXPORT_NAME ${name})
  if(NOT TARGET marg::${name})
    add_library(marg::${name} ALIAS ${tgt})
  endif()
  # The folders' CMakeLists give source-tree include paths; installed, they are one root.
  get_target_property(dirs ${tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(dirs)
    set(wrapped)
    foreach(d ${dirs})
      if(d MATCHES "^\\$<")
        list(APPEND wrapped "${d}")
      else()
        list(APPEND wrapped "$<BUILD_INTERFACE:${d}>")
        if(MARG_INSTALL)
          install(DIRECTORY ${d}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${MARG_INCLUDE_SUBDIR})
        endif()
      endif()
    endforeach()
    list(APPEND wrapped "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/${MARG_INCLUDE_SUBDIR}>")
    set_target_properties(${tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${wrapped}")
  endif()
endforeach()
target_compile_features(marg_core PUBLIC cxx_std_17)

if(MARG_INSTALL)
  install(TARGETS ${MARG_EXPORTED} EXPORT margTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(MARG_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/marg)
  install(EXPORT margTargets NAMESPACE marg:: DESTINATION ${MARG_CMAKE_DIR})
  configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/margConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/margConfig.cmake INSTALL_DESTINATION ${MARG_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/margConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/margConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/margConfigVersion.cmake
    DESTINATION ${MARG_CMAKE_DIR})
endif()
