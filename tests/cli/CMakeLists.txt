if(TARGET dvio)
  dvio_add_test(test_cli_run SOURCES test_cli_run.cpp LABEL e2e)
  add_dependencies(test_cli_run dvio dvio_testplugin_calib)  # testcalib: the bind errors
endif()
