# Weight file reader (include/henav/ssc/weights.hpp, docs/weights-format.md).
list(APPEND HENAV_SSC_SOURCES weights_reader.cpp weights_types.cpp)
