# henav::ssc is assembled from one list file per area, each appending to HENAV_SSC_SOURCES
# (and setting per-file ISA flags on its own kernels with henav_ssc_isa_sources):
#   weights.cmake  weight file reader          tensor.cmake  tensors, arena, dense kernels
#   sparse.cmake   sparse tensors, rulebooks, sparse kernels
set(HENAV_SSC_SOURCES context.cpp)

# henav_ssc_isa_sources(avx2|avx512 <files>...): compile these files for that ISA only; the
# dispatcher calls them only when the CPU has it (see include/henav/ssc/context.hpp).
function(henav_ssc_isa_sources isa)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    return()
  endif()
  if(isa STREQUAL "avx2")
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-mf16c")
  elseif(isa STREQUAL "avx512")
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512dq;-mavx512vl;-mfma")
  else()
    message(FATAL_ERROR "henav_ssc_isa_sources: unknown ISA ${isa}")
  endif()
endfunction()

foreach(area weights tensor sparse attention io graph)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()

list(LENGTH HENAV_SSC_SOURCES _n)
if(_n GREATER 1)
  henav_add_library(ssc SOURCES ${HENAV_SSC_SOURCES} PUBLIC_DEPS henav::core)
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(henav_ssc PRIVATE OpenMP::OpenMP_CXX)
    target_compile_definitions(henav_ssc PRIVATE HENAV_HAVE_OPENMP=1)
  endif()
  # A static henav_ssc carries OpenMP in its link interface: the package config must find it.
  set(HENAV_SSC_USES_OPENMP ${OpenMP_CXX_FOUND} CACHE INTERNAL "henav_ssc links OpenMP")
endif()
