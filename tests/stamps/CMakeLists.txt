# Issue 23 A: outputs in the recording's own clock, exact to the nanosecond.
dvio_add_test(test_stamps SOURCES test_stamps.cpp LIBRARIES dvio_core)
if(TARGET dvio)
  dvio_add_test(test_stamps_cli SOURCES test_stamps_cli.cpp LABEL e2e)
  add_dependencies(test_stamps_cli dvio)
endif()
