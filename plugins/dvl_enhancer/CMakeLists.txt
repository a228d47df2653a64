# DVL-aided feature enhancement (paper Sec. IV) as a feature refiner; the geometry headers are shared
# with tests/plugins_enhancer.
dvio_add_plugin(dvl_enhancer SOURCES dvl_enhancer.cpp)
