# Keyframe selection and marginalization (paper Sec. III.F) as the clone policy; the logic header is
# shared with tests/plugins_keyframe.
dvio_add_plugin(keyframe SOURCES keyframe.cpp)
