# Real recordings (issue 23): the A-KIT Snapir survey (../shared/data/akit-snapir) and the EuRoC
# fixture with a DVL and pressure sensor synthesized from its ground truth, through the kernel with
# the shipped case configs; the gate recovery on a simulated run with a deliberately wrong state.
# Skipped with a message where ../shared is absent.
if(TARGET dvio_core AND TARGET dvio_sim AND TARGET dvio_eval AND TARGET dvio_sources)
  dvio_add_test(test_real_surveys SOURCES test_real_surveys.cpp LIBRARIES dvio_core dvio_sim dvio_eval dvio_sources LABEL e2e)
  add_dependencies(test_real_surveys dvio_plugin_dvl_imu_init dvio_plugin_dvl_velocity dvio_plugin_pressure)
  # GateRecoveryCli runs the dvio command; trees without apps/ (CI's sanitizer tree) build no app.
  if(TARGET dvio)
    add_dependencies(test_real_surveys dvio)
  endif()
endif()
