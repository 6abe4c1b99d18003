# Hover setpoint: vx, vy body-frame velocity in m/s, yaw_rate in deg/s, z_distance height above ground in m.
std_msgs/Header header
float32 vx
float32 vy
float32 yaw_rate
float32 z_distance
