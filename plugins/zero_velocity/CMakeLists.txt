# Zero-velocity updates (standstill from the IMU and feature disparity); the model header is
# shared with tests/plugins_zero_velocity.
dvio_add_plugin(zero_velocity SOURCES zero_velocity.cpp LIBRARIES ${OpenCV_LIBS})
