file(GLOB DVIO_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dvio_sim STATIC ${DVIO_SIM_SOURCES})
target_include_directories(dvio_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dvio_sim PUBLIC dvio_core ${OpenCV_LIBS} yaml-cpp::yaml-cpp fmt::fmt PRIVATE dvio_warnings)
# The synthetic: scheme finds configs/scenarios/NAME.yaml in the source tree too (synthetic_scheme.cpp).
target_compile_definitions(dvio_sim PRIVATE DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
