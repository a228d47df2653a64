file(GLOB DVIO_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# nlohmann-json3-dev (header only): reading saved evaluation results back (results_io.cpp).
find_package(nlohmann_json 3 REQUIRED)
add_library(dvio_eval STATIC ${DVIO_EVAL_SOURCES})
target_include_directories(dvio_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dvio_eval PUBLIC dvio_core ${OpenCV_LIBS} fmt::fmt PRIVATE dvio_warnings nlohmann_json::nlohmann_json)
