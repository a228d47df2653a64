# dvio_sources — recordings as streaming sources (the dataset folder, EuRoC/ASL folders, Water
# Linked JSON logs, ROS1 bags).  Linked by the app and the tests, never by plugins (they see streams, not formats).
find_package(RosbagStorage REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# bag_file.cpp decompresses bz2 chunks itself (lz4: roslz4, which rosbag_storage links).
find_package(BZip2 REQUIRED)
add_library(dvio_sources STATIC
  src/sources.cpp src/folder.cpp src/folder_writer.cpp src/meta.cpp src/euroc.cpp src/waterlinked_json.cpp src/ros_msg.cpp src/bag.cpp src/bag_file.cpp src/bag_writer.cpp)
target_include_directories(dvio_sources PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(dvio_sources PUBLIC dvio::core PRIVATE RosbagStorage::RosbagStorage nlohmann_json::nlohmann_json BZip2::BZip2
                                                             dvio_warnings)
# rosbag's headers trip -Wpedantic / -Wextra; they are system headers here.
get_target_property(_rbs_inc RosbagStorage::RosbagStorage INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(dvio_sources SYSTEM PRIVATE ${_rbs_inc})
