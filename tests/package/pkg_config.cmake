# Build a consumer from henav.pc alone, then run it.
set(ENV{PKG_CONFIG_PATH} "${STAGE}/lib/pkgconfig")
execute_process(COMMAND ${PKG_CONFIG} --cflags --libs henav OUTPUT_VARIABLE flags RESULT_VARIABLE rc
                OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pkg-config henav failed")
endif()
separate_arguments(flags UNIX_COMMAND "${flags}")
# FCL's own .pc asks for -std=c++11; henav needs C++17, and the last -std wins.
execute_process(COMMAND ${CXX} ${SOURCE} -o ${OUT} ${flags} -std=c++17 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "compiling with pkg-config flags failed: ${flags}")
endif()
execute_process(COMMAND ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer built with pkg-config failed (${rc})")
endif()
