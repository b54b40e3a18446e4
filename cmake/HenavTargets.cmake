# henav_add_library(<component> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates henav_<component>, alias henav::<component>, export name <component>, in the
# export set henav-<component>-targets.
function(henav_add_library component)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target henav_${component})
  add_library(${target} ${ARG_SOURCES})
  add_library(henav::${component} ALIAS ${target})
  set_target_properties(${target} PROPERTIES
    EXPORT_NAME ${component}
    OUTPUT_NAME henav_${component}
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(BUILD_SHARED_LIBS)
    target_compile_definitions(${target} PUBLIC HENAV_SHARED_BUILD)
  endif()
  henav_setup_target(${target})
  set_property(GLOBAL APPEND PROPERTY HENAV_COMPONENTS ${component})
endfunction()
