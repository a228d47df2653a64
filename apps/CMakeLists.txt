file(GLOB DVIO_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dvio/*.cpp)
add_executable(dvio ${DVIO_APP_SOURCES})
target_link_libraries(dvio PRIVATE dvio_core dvio_sim dvio_eval dvio_sources CLI11::CLI11 fmt::fmt dvio_warnings)
set_target_properties(dvio PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS dvio RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `dvio sim` and the synthetic: source find configs/scenarios/NAME.yaml in the source tree too.
target_compile_definitions(dvio PRIVATE DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
