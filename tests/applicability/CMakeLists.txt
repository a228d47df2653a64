# Issue 26, items 1-2: a case knows what it needs (a case whose sensor plugin has none of its
# streams in the recording is "not applicable", exit 3), and the pose output does not hang on the
# camera (poses at output.rate while frames are missing).  Through the dvio command, as a user runs it.
if(TARGET dvio)
  dvio_add_test(test_case_applicability SOURCES test_case_applicability.cpp LABEL e2e)
  get_property(dvio_all_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
  add_dependencies(test_case_applicability dvio ${dvio_all_plugins})
endif()
