# Case 6 (IMU + DVL + pressure): model costs and the whole-run real-time factor (issue 4).
if(TARGET dvio_core AND TARGET dvio_sim)
  dvio_add_benchmark(bench_case06 SOURCES bench_case06.cpp LIBRARIES dvio_core dvio_sim)
  target_include_directories(bench_case06 PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_velocity
    ${PROJECT_SOURCE_DIR}/plugins/pressure ${PROJECT_SOURCE_DIR}/plugins/dvl_imu_init)
  target_compile_definitions(bench_case06 PRIVATE DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(bench_case06 dvio_plugin_dvl_velocity dvio_plugin_pressure dvio_plugin_dvl_imu_init)
endif()
