# zero_velocity plugin: update Jacobians, disparity and the standstill test (dvio/standstill.hpp)
# on simulated and real (EuRoC fixture) IMU data; the plugin in the kernel (NEES while still,
# detection on still/moving data, case 11 on the EuRoC fixture).
dvio_add_test(test_zero_velocity_model SOURCES test_zero_velocity_model.cpp LIBRARIES dvio::sdk yaml-cpp::yaml-cpp
  ${OpenCV_LIBS})
target_include_directories(test_zero_velocity_model PRIVATE ${PROJECT_SOURCE_DIR}/plugins/zero_velocity)
if(TARGET dvio_core)
  dvio_add_test(test_zero_velocity_plugin SOURCES test_zero_velocity_plugin.cpp LIBRARIES dvio_core LABEL e2e)
  add_dependencies(test_zero_velocity_plugin dvio_plugin_zero_velocity dvio_plugin_dvl_imu_init
    dvio_plugin_visual_msckf)
endif()
