# Simulator, scenario files and dataset I/O (issue 3).
dvio_add_test(sim_tests
  SOURCES test_trajectory.cpp test_sensors.cpp test_simulator.cpp test_scenario.cpp test_dataset_io.cpp
          test_trajectory_check.cpp
  LIBRARIES dvio_sim dvio_core dvio_sources)
