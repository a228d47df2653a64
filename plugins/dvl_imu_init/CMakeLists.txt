# DVL-IMU-pressure initializer (static and DVL-aided alignment); the algorithm header is shared
# with tests/plugins_init.
dvio_add_plugin(dvl_imu_init SOURCES dvl_imu_init.cpp)
