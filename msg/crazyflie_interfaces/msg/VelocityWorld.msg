# Velocity setpoint in the world frame (ENU): vel in m/s, yaw_rate in deg/s as crazyswarm2 forwards it to the firmware.
std_msgs/Header header
geometry_msgs/Vector3 vel
float32 yaw_rate
