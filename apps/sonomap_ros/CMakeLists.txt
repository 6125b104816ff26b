# sonomap_ros: the ROS 1 node (docs/ros.md), against Debian's ROS 1 packages found by pkg-config
# (the top-level CMakeLists.txt); no catkin. ROS 1's generated message headers do not compile as
# C++20 (std::allocator<void>::rebind is gone), so the node is C++17 and reaches sonomap through
# mapping_core, a C++20 library whose header uses standard types only.
add_library(sonomap_ros_core STATIC mapping_core.cpp)
target_link_libraries(sonomap_ros_core PRIVATE Sonomap::pipeline Sonomap::acoustics Sonomap::io)
sonomap_target_defaults(sonomap_ros_core)

add_executable(sonomap_ros sonomap_node.cpp ros_params.cpp voxel_messages.cpp)
target_link_libraries(sonomap_ros PRIVATE sonomap_ros_core PkgConfig::SONOMAP_ROS_DEPS yaml-cpp
                                          nlohmann_json::nlohmann_json)
sonomap_target_defaults(sonomap_ros)
set_target_properties(sonomap_ros PROPERTIES CXX_STANDARD 17)
# roscpp's headers still use boost::bind's global placeholders; say so to silence boost's notice.
target_compile_definitions(sonomap_ros PRIVATE BOOST_BIND_GLOBAL_PLACEHOLDERS)
install(TARGETS sonomap_ros RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
