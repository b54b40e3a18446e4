add_executable(henav_cli main.cpp cmd_demo.cpp cmd_world.cpp cmd_info.cpp cmd_sim.cpp cmd_report.cpp cmd_eval.cpp cmd_dataset.cpp cmd_replan.cpp cli_common.cpp)
set_target_properties(henav_cli PROPERTIES
  OUTPUT_NAME henav
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(henav_cli PRIVATE henav::henav CLI11::CLI11)
henav_setup_target(henav_cli)
if(HENAV_INSTALL)
  install(TARGETS henav_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
