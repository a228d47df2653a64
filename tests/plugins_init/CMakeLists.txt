# dvl_imu_init initializer: alignment algorithms on simulated data, and the plugin's role.
dvio_add_test(test_dvl_imu_init_core SOURCES test_dvl_imu_init_core.cpp LIBRARIES dvio::sdk)
target_include_directories(test_dvl_imu_init_core PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_imu_init
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
dvio_add_test(test_dvl_imu_init_plugin SOURCES test_dvl_imu_init_plugin.cpp LIBRARIES dvio_core)
target_include_directories(test_dvl_imu_init_plugin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_imu_init
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_dvl_imu_init_plugin dvio_plugin_dvl_imu_init)
# Through the kernel: the EuRoC fixture with configs/case08.yaml, and the initializer's streams.
if(TARGET dvio_core AND TARGET dvio_sim)
  dvio_add_test(test_init_e2e SOURCES test_init_e2e.cpp LIBRARIES dvio_core dvio_sim LABEL e2e)
  target_include_directories(test_init_e2e PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_imu_init)
  add_dependencies(test_init_e2e dvio_plugin_dvl_imu_init dvio_plugin_visual_msckf dvio_plugin_dvl_velocity
    dvio_plugin_pressure)
endif()
