# Full-state setpoint (crazyswarm2 cmd_full_state), lab world frame ENU: pose.position in m,
# pose.orientation the attitude (the bridge sends yaw only), twist.linear m/s and acc m/s²
# feed-forward, twist.angular rad/s (the servers pass it on; the firmware packet is mrad/s).
std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Vector3 acc
