cmake_minimum_required(VERSION 3.8)
project(motion_capture_tracking_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Subset of IMRCLab/motion_capture_tracking's interfaces (1.0.5): what its node publishes on
# /poses, same names and fields as upstream, so a lab's mocap node and ours interoperate.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/NamedPose.msg"
  "msg/NamedPoseArray.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
