# Trajectory evaluation (dvio_eval, `dvio eval`): issue 3, item 5.
dvio_add_test(test_eval
  SOURCES test_alignment.cpp test_association.cpp test_metrics.cpp test_nees.cpp test_plot.cpp test_rpe.cpp
          test_results_io.cpp
  LIBRARIES dvio_eval)

# Runs the built `dvio` binary (exit codes, stdout/stderr, --json, --plot).
if(TARGET dvio)
  dvio_add_test(test_eval_cli SOURCES test_eval_cli.cpp LIBRARIES dvio_eval)
  add_dependencies(test_eval_cli dvio)
endif()
