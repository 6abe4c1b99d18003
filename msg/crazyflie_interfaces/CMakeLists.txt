cmake_minimum_required(VERSION 3.8)
project(crazyflie_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Subset of IMRCLab/crazyswarm2 crazyflie_interfaces; same names and fields as upstream so
# that our nodes interoperate with a real crazyflie_server.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FullState.msg"
  "msg/Hover.msg"
  "msg/Status.msg"
  "msg/VelocityWorld.msg"
  "srv/Arm.srv"
  "srv/Land.srv"
  "srv/NotifySetpointsStop.srv"
  "srv/Takeoff.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
