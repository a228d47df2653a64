# Visual MSCKF plugin (paper §III.E, Eq. 7-10; front end of §V).
#
# The math (camera model Jacobians, triangulation, nullspace projection, gating, compression) and
# the image front end live in a static library so that the unit tests and benchmarks compile exactly
# the code the loadable module runs.  The library only uses the SDK (dvio::sdk) and OpenCV.
add_library(dvio_visual_msckf_core STATIC
  src/camera_measurement.cpp
  src/triangulation.cpp
  src/msckf_update.cpp
  src/feature_database.cpp
  src/clahe.cpp
  src/klt_front_end.cpp
  src/track_drawing.cpp
  src/visual_msckf.cpp)
target_include_directories(dvio_visual_msckf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dvio_visual_msckf_core PUBLIC dvio::sdk ${OpenCV_LIBS} PRIVATE dvio_warnings)
# Linked into a module built with hidden visibility: keep the same visibility here.
set_target_properties(dvio_visual_msckf_core PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

dvio_add_plugin(visual_msckf
  SOURCES src/plugin_export.cpp
  LIBRARIES dvio_visual_msckf_core ${OpenCV_LIBS})
