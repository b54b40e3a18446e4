# henav_setup_target(<target>): warnings, standard, PIC, visibility and optional -march/sanitizers.
# Everything here is PRIVATE so nothing leaks into consumers, except the C++17 requirement.
function(henav_setup_target target)
  get_target_property(_type ${target} TYPE)
  if(_type STREQUAL "INTERFACE_LIBRARY")
    target_compile_features(${target} INTERFACE cxx_std_17)
    return()
  endif()
  target_compile_features(${target} PUBLIC cxx_std_17)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
    if(HENAV_WARNINGS_AS_ERRORS)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
    if(HENAV_NATIVE)
      target_compile_options(${target} PRIVATE -march=native)
    endif()
    if(HENAV_SANITIZE)
      string(REPLACE ";" "," _san "${HENAV_SANITIZE}")
      target_compile_options(${target} PRIVATE -fsanitize=${_san} -fno-omit-frame-pointer
                                               -fno-sanitize-recover=undefined)
      target_link_options(${target} PUBLIC -fsanitize=${_san})
    endif()
  endif()
  set_target_properties(${target} PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
endfunction()
