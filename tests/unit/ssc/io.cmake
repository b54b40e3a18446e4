# SemanticKITTI I/O and completion metrics (suites KittiIo*, CompletionMetrics*).
list(APPEND HENAV_SSC_TEST_SOURCES test_kitti_io.cpp test_metrics.cpp)

# The same metrics from Python (tools/ssc_metrics.py) and from `henav eval`, and the training
# side (tools/lbscnet/train.py: losses, data, a short run; needs torch, so labelled torch too).
execute_process(COMMAND /usr/bin/python3 -c "import numpy" RESULT_VARIABLE _henav_io_numpy_rc OUTPUT_QUIET ERROR_QUIET)
if(_henav_io_numpy_rc EQUAL 0)
  if(TARGET henav_cli)
    add_test(NAME Metrics.cpp_equals_python
             COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_ssc_metrics.py $<TARGET_FILE:henav_cli>)
  else()
    add_test(NAME Metrics.cpp_equals_python COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_ssc_metrics.py)
  endif()
  set_tests_properties(Metrics.cpp_equals_python PROPERTIES LABELS unit)
endif()
execute_process(COMMAND /usr/bin/python3 -c "import torch, numpy" RESULT_VARIABLE _henav_io_torch_rc OUTPUT_QUIET ERROR_QUIET)
if(_henav_io_torch_rc EQUAL 0)
  add_test(NAME Lbscnet.training COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_lbscnet_train.py)
  set_tests_properties(Lbscnet.training PROPERTIES LABELS "unit;slow;torch" ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
endif()
