# Issue 23 B: `dvio deadreckon`, the baseline every real-data figure is compared with.
if(TARGET dvio)
  dvio_add_test(test_deadreckon_cli SOURCES test_deadreckon_cli.cpp LIBRARIES Eigen3::Eigen LABEL e2e)
  add_dependencies(test_deadreckon_cli dvio)
endif()
