# Weight file tests (suites Weights*): round trips, the corruption sweep, binding, and files
# written by tools/henav_weights.py.
list(APPEND HENAV_SSC_TEST_SOURCES test_weights.cpp test_weights_corrupt.cpp test_weights_python.cpp)
set_source_files_properties(test_weights_python.cpp PROPERTIES
  COMPILE_DEFINITIONS "HENAV_WEIGHTS_TEST_DATA=\"${PROJECT_SOURCE_DIR}/tests/data/weights\"")

# The Python writer/reader's own self-test, when Debian's numpy is there (apt python3-numpy).
# Always /usr/bin/python3: an earlier python3 on PATH does not see Debian's packages.
execute_process(COMMAND /usr/bin/python3 -c "import numpy" RESULT_VARIABLE _henav_numpy_rc
                OUTPUT_QUIET ERROR_QUIET)
if(_henav_numpy_rc EQUAL 0)
  add_test(NAME Weights.python_roundtrip
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_henav_weights.py)
  set_tests_properties(Weights.python_roundtrip PROPERTIES LABELS unit)
else()
  message(STATUS "henav: /usr/bin/python3 lacks numpy, skipping Weights.python_roundtrip")
endif()

# The PyTorch reference of LBSCNet (tools/lbscnet) and its exporter/converter, when Debian's
# python3-torch is installed (about 45 s on 2 cores, so labelled slow as well).
execute_process(COMMAND /usr/bin/python3 -c "import torch, numpy" RESULT_VARIABLE _henav_torch_rc
                OUTPUT_QUIET ERROR_QUIET)
if(_henav_torch_rc EQUAL 0)
  add_test(NAME Lbscnet.python_reference COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_lbscnet.py)
  set_tests_properties(Lbscnet.python_reference PROPERTIES LABELS "unit;slow;torch")
else()
  message(STATUS "henav: /usr/bin/python3 lacks torch, skipping Lbscnet.python_reference")
endif()
