# Wake field felt by one agent, evaluated at its own position from the wakes of its
# neighbours (Beaver et al., line flocking). World frame ENU, SI units.
std_msgs/Header header

# Agent that this field is evaluated for (e.g. "cf1").
string agent_id

# Upwash W at the agent, m^2/s (positive = helpful lift).
float64 w
# Rolling tendency M at the agent, m^3/s (signed, counter-clockwise positive about the heading).
float64 m
# Cost to flock E = kappa*|M| - W, m^2/s (kappa in 1/m).
float64 e

# Spatial gradients of W, M and E in the world frame, per metre:
# grad_w in m/s, grad_m in m^2/s, grad_e in m/s.
geometry_msgs/Vector3 grad_w
geometry_msgs/Vector3 grad_m
geometry_msgs/Vector3 grad_e

# Partial time derivatives with neighbours moving at constant velocity, per second:
# dw_dt in m^2/s^2, dm_dt in m^3/s^2, de_dt in m^2/s^2.
float64 dw_dt
float64 dm_dt
float64 de_dt

# Number of neighbour wakes that contributed to this field.
uint32 contributors

# Mean upwash speed over the agent's span used by the drag law, m/s.
float64 upwash_speed
