# DVL velocity update (paper Eq. 5); the model header is shared with tests/plugins_dvl.
dvio_add_plugin(dvl_velocity SOURCES dvl_velocity.cpp)
