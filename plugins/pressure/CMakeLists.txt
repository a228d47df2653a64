# Pressure (depth) update (paper Eq. 6); the model header is shared with tests/plugins_pressure.
dvio_add_plugin(pressure SOURCES pressure.cpp)
