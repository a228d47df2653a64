# Robustness (issue 17): every bad input of the catalogue in docs/reliability.md, run through the
# built binary and checked against the catalogue's exact message and exit code; and the declared
# ranges of every plugin parameter.
if(TARGET dvio)
  dvio_add_test(test_robustness_cli SOURCES test_robustness_cli.cpp LABEL e2e)
  add_dependencies(test_robustness_cli dvio)
  get_property(dvio_all_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
  add_dependencies(test_robustness_cli ${dvio_all_plugins})
endif()
dvio_add_test(test_param_ranges SOURCES test_param_ranges.cpp LIBRARIES dvio_core)
get_property(dvio_all_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
if(dvio_all_plugins)
  add_dependencies(test_param_ranges ${dvio_all_plugins})
endif()
dvio_add_test(test_time_sanity SOURCES test_time_sanity.cpp LIBRARIES dvio_core)
