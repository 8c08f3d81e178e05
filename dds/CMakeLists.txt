# osteon::dds: the DDS output and `osteon watch`'s reader on Eclipse Cyclone DDS's C API
# (README, "DDS"). The IDL is in the tree (idl/), compiled at build time by idlc_generate:
#   idl/osteon/msg/Skeleton.idl  osteon's own topics osteon/skeleton and osteon/description
#   idl/ros/...                  ROS 2's tf2_msgs/TFMessage and what it includes, in rosidl_dds's
#                                layout (<pkg>/msg/dds_/<Type>_.idl), without XTypes type
#                                information (idlc -t) so that ROS 2 readers match by type name.

idlc_generate(TARGET osteon_dds_osteon_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/osteon/msg/Skeleton.idl
  DEFAULT_EXTENSIBILITY final)
set(OSTEON_ROS_IDL_DIR ${CMAKE_CURRENT_SOURCE_DIR}/idl/ros CACHE INTERNAL "ROS 2 IDL (rosidl_dds layout)")
set(_ros_idl
  ${OSTEON_ROS_IDL_DIR}/builtin_interfaces/msg/dds_/Time_.idl
  ${OSTEON_ROS_IDL_DIR}/std_msgs/msg/dds_/Header_.idl
  ${OSTEON_ROS_IDL_DIR}/geometry_msgs/msg/dds_/Vector3_.idl
  ${OSTEON_ROS_IDL_DIR}/geometry_msgs/msg/dds_/Quaternion_.idl
  ${OSTEON_ROS_IDL_DIR}/geometry_msgs/msg/dds_/Transform_.idl
  ${OSTEON_ROS_IDL_DIR}/geometry_msgs/msg/dds_/TransformStamped_.idl
  ${OSTEON_ROS_IDL_DIR}/tf2_msgs/msg/dds_/TFMessage_.idl)
idlc_generate(TARGET osteon_dds_ros_idl FILES ${_ros_idl} BASE_DIR ${OSTEON_ROS_IDL_DIR}
  INCLUDES ${OSTEON_ROS_IDL_DIR} DEFAULT_EXTENSIBILITY final NO_TYPE_INFO)

# The generated C compiled once each (idlc_generate's targets are INTERFACE libraries that would
# compile their sources into every consumer).
add_library(osteon_dds_types STATIC)
target_link_libraries(osteon_dds_types PRIVATE osteon_dds_osteon_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(osteon_dds_types PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
set_target_properties(osteon_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
# ROS 2's types alone: the output links them, and so does the tests' independent subscriber.
add_library(osteon_ros_tf_types STATIC)
target_link_libraries(osteon_ros_tf_types PRIVATE osteon_dds_ros_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(osteon_ros_tf_types PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
set_target_properties(osteon_ros_tf_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(osteon_dds src/dds_output.cpp src/watch.cpp)
add_library(osteon::dds ALIAS osteon_dds)
set_target_properties(osteon_dds PROPERTIES EXPORT_NAME dds OUTPUT_NAME osteon_dds POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_dds PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_dds PUBLIC osteon::bridge PRIVATE osteon_dds_types osteon_ros_tf_types CycloneDDS::ddsc
  fmt::fmt nlohmann_json::nlohmann_json)
target_compile_features(osteon_dds PUBLIC cxx_std_23)
osteon_target_warnings(osteon_dds)
