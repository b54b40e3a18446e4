# Self-contained headers: one translation unit per public header, compiled (not linked).
file(GLOB_RECURSE _henav_public_headers CONFIGURE_DEPENDS
     RELATIVE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include/henav/*.hpp)
set(_henav_header_tus "")
foreach(header IN LISTS _henav_public_headers)
  string(MAKE_C_IDENTIFIER "${header}" _id)
  set(_tu ${CMAKE_CURRENT_BINARY_DIR}/headers/${_id}.cpp)
  file(CONFIGURE OUTPUT ${_tu} CONTENT "#include \"${header}\"\n#include \"${header}\"\n")
  list(APPEND _henav_header_tus ${_tu})
endforeach()
add_library(henav_header_check OBJECT ${_henav_header_tus})
target_link_libraries(henav_header_check PRIVATE henav::henav)
henav_setup_target(henav_header_check)
