# Install rules and the CMake package export (one export set per component, namespace henav::).
include(CMakePackageConfigHelpers)

get_property(HENAV_COMPONENTS GLOBAL PROPERTY HENAV_COMPONENTS)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/henav
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp" PATTERN "*.def")
install(FILES ${PROJECT_BINARY_DIR}/include/henav/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/henav)

set(HENAV_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/henav)
foreach(component IN LISTS HENAV_COMPONENTS)
  install(TARGETS henav_${component} EXPORT henav-${component}-targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT henav-${component}-targets NAMESPACE henav::
          FILE henav-${component}-targets.cmake DESTINATION ${HENAV_CMAKE_DIR})
endforeach()
install(TARGETS henav_all EXPORT henav-umbrella-targets)
install(EXPORT henav-umbrella-targets NAMESPACE henav::
        FILE henav-umbrella-targets.cmake DESTINATION ${HENAV_CMAKE_DIR})

if(NOT DEFINED HENAV_SSC_USES_OPENMP)
  set(HENAV_SSC_USES_OPENMP FALSE)
endif()
configure_package_config_file(cmake/henavConfig.cmake.in
  ${PROJECT_BINARY_DIR}/henavConfig.cmake
  INSTALL_DESTINATION ${HENAV_CMAKE_DIR})
# 0.x: a new minor may break the API, so only the same minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/henavConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/henavConfig.cmake ${PROJECT_BINARY_DIR}/henavConfigVersion.cmake
        DESTINATION ${HENAV_CMAKE_DIR})

# pkg-config, with paths joined the way fmt does (absolute install dirs stay absolute). The
# prefix is taken relative to the .pc file, which assumes the default lib/pkgconfig depth.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(HENAV_PC_LIBDIR "${CMAKE_INSTALL_LIBDIR}")
else()
  set(HENAV_PC_LIBDIR "\${exec_prefix}/${CMAKE_INSTALL_LIBDIR}")
endif()
if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(HENAV_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
else()
  set(HENAV_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
# Link order: dependents before their dependencies.
set(HENAV_PC_LIBS "")
foreach(component IN LISTS HENAV_COMPONENTS)
  set(HENAV_PC_LIBS "-lhenav_${component} ${HENAV_PC_LIBS}")
endforeach()
string(STRIP "${HENAV_PC_LIBS}" HENAV_PC_LIBS)
# Static libraries carry their private dependencies: henav_ssc's OpenMP runtime.
set(HENAV_PC_EXTRA_LIBS "")
if(NOT BUILD_SHARED_LIBS AND HENAV_SSC_USES_OPENMP)
  set(HENAV_PC_EXTRA_LIBS "-fopenmp")
endif()
configure_file(cmake/henav.pc.in ${PROJECT_BINARY_DIR}/henav.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/henav.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
