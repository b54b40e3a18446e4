# SemanticKITTI SSC file formats and completion metrics (kitti_io.hpp, metrics.hpp).
list(APPEND HENAV_SSC_SOURCES io_kitti.cpp io_metrics.cpp)
