# FindRosbagStorage: Debian 12's rosbag_storage (librosbag-storage-dev) without catkin.
# Its own CMake config and pkg-config file need catkin, and its bag.h includes pluginlib, which
# Debian ships as the ROS 2 package with headers under /usr/include/<pkg>/<pkg>/ (pluginlib,
# class_loader, rcpputils, rcutils, ament_index_cpp).  This module finds the headers and
# libraries directly and defines
#   RosbagStorage::RosbagStorage  (rosbag_storage, roslz4, rostime, roscpp_serialization, cpp_common,
#                                  console_bridge, Boost.Filesystem)
#   RosbagStorage_FOUND
set(_rbs_missing)
find_path(RosbagStorage_INCLUDE_DIR rosbag/bag.h)
find_path(RosbagStorage_ROS_INCLUDE_DIR ros/time.h)
set(_rbs_incs ${RosbagStorage_INCLUDE_DIR} ${RosbagStorage_ROS_INCLUDE_DIR})
foreach(_h pluginlib/class_loader.hpp:pluginlib class_loader/multi_library_class_loader.hpp:class_loader
           rcpputils/shared_library.hpp:rcpputils rcutils/allocator.h:rcutils
           ament_index_cpp/get_package_prefix.hpp:ament_index_cpp)
  string(REPLACE ":" ";" _pair ${_h})
  list(GET _pair 0 _file)
  list(GET _pair 1 _suffix)
  find_path(RosbagStorage_${_suffix}_INCLUDE_DIR ${_file} PATH_SUFFIXES ${_suffix})
  if(RosbagStorage_${_suffix}_INCLUDE_DIR)
    list(APPEND _rbs_incs ${RosbagStorage_${_suffix}_INCLUDE_DIR})
  else()
    list(APPEND _rbs_missing ${_file})
  endif()
endforeach()
find_library(RosbagStorage_LIBRARY rosbag_storage)
set(_rbs_extra roslz4 rostime roscpp_serialization cpp_common console_bridge boost_filesystem)
set(_rbs_libs)
foreach(_l ${_rbs_extra})
  find_library(RosbagStorage_${_l}_LIBRARY ${_l})
  if(RosbagStorage_${_l}_LIBRARY)
    list(APPEND _rbs_libs ${RosbagStorage_${_l}_LIBRARY})
  else()
    list(APPEND _rbs_missing ${_l})
  endif()
endforeach()
include(FindPackageHandleStandardArgs)
string(REPLACE ";" " " _rbs_missing_text "${_rbs_missing}")
find_package_handle_standard_args(RosbagStorage
  REQUIRED_VARS RosbagStorage_LIBRARY RosbagStorage_INCLUDE_DIR RosbagStorage_ROS_INCLUDE_DIR
  REASON_FAILURE_MESSAGE "install librosbag-storage-dev libroslz4-dev libroscpp-core-dev (scripts/install-deps.sh), missing: ${_rbs_missing_text}")
if(RosbagStorage_FOUND AND NOT _rbs_missing AND NOT TARGET RosbagStorage::RosbagStorage)
  add_library(RosbagStorage::RosbagStorage UNKNOWN IMPORTED)
  set_target_properties(RosbagStorage::RosbagStorage PROPERTIES
    IMPORTED_LOCATION "${RosbagStorage_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${_rbs_incs}"
    INTERFACE_LINK_LIBRARIES "${_rbs_libs}")
elseif(_rbs_missing)
  set(RosbagStorage_FOUND FALSE)
endif()
mark_as_advanced(RosbagStorage_INCLUDE_DIR RosbagStorage_ROS_INCLUDE_DIR RosbagStorage_LIBRARY)
