# targets/ (node-sim, node-linux) needs the simulation and the Linux HAL: a tool.
if(MARG_BUILD_TOOLS)
  marg_add_subdirs()
else()
  marg_add_subdirs(EXCLUDE targets)
endif()
