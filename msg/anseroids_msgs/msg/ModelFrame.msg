# Where the model plane is in the lab (fleet file `lab.frame`). Published by the bridge: every
# cycle with `lab.frame: moving`, at 10 Hz when fixed. A drone's model position is its lab
# position through the fleet's static lab transform (lab.origin, heading_rad, scale), plus
# (travelled + v_ref * (t - header.stamp)) along theta_g, t being the pose's stamp.
std_msgs/Header header

# true: the model plane slides along theta_g (lab.frame: moving); false: fixed in the lab.
bool moving

# Direction the frame travels in the model plane, rad CCW from model +x (controller.theta_g).
float64 theta_g
# Model metres the frame has travelled along theta_g at header.stamp.
float64 travelled
# The frame's speed along theta_g at header.stamp, model m/s.
float64 v_ref
