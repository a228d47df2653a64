if(TARGET dvio)
  dvio_add_test(test_cli_run SOURCES test_cli_run.cpp LABEL e2e)
  add_dependencies(test_cli_run dvio dvio_testplugin_calib)  # testcalib: the bind errors
  # The common options, spellings and did-you-mean of every subcommand (issue 25 item 6).
  dvio_add_test(test_cli_options SOURCES test_cli_options.cpp LABEL e2e)
  add_dependencies(test_cli_options dvio)
endif()
