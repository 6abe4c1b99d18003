# Status of one agent's constraint-driven flocking controller after a solve.
# header.stamp: when this step's /<id>/cmd_vel was published (wall clock).
std_msgs/Header header

# Agent that this status belongs to (e.g. "cf1").
string agent_id

# Controller mode: nominal QP, relaxed (flock-cost constraint dropped: Problem 2) or seeking
# (outside its predecessor's upwash the drone heads for its seat in the V).
uint8 MODE_NOMINAL=0
uint8 MODE_RELAXED=1
uint8 MODE_SEEKING=2
uint8 mode

# Desired cruise speed v*, m/s.
float64 v_star
# Predicted rate of change of the cost to flock dE/dt under the chosen input, m^2/s^2.
float64 e_dot_predicted
# Cost to flock E, m^2/s; upwash W, m^2/s; rolling tendency M, m^3/s.
float64 e
float64 w
float64 m

# Commanded forward speed, m/s, and yaw rate, rad/s (counter-clockwise positive).
float64 v_cmd
float64 omega_cmd

# Names of constraints active at the solution, any of:
# "v_min", "v_max", "omega_min", "omega_max", "heading_band", "flock_cost".
string[] active_constraints

# Agent this one is following ("" if none).
string leader
# Number of neighbours considered in the solve.
uint32 neighbours
# Wall-clock time spent in the solver, microseconds.
float64 solve_time_us

# Latency of this command (wall clock of this host, like the motion-capture stamps on a
# testbed computer).
# Header stamp of this agent's own /<id>/pose that the step used (motion-capture time).
builtin_interfaces/Time pose_stamp
# From that pose's arrival at this node (middleware receive time) to /<id>/cmd_vel being
# published, microseconds; includes waiting for the wake field computed from it.
float64 pose_to_cmd_us
# From the arrival of the input that triggered the step (see trigger) to /<id>/cmd_vel being
# published, microseconds: this node's own processing.
float64 trigger_to_cmd_us
# What triggered the step: a new /<id>/wake, a new own pose (while no wake field arrives), or
# the fallback deadline (no wake field for one control period).
uint8 TRIGGER_WAKE=0
uint8 TRIGGER_OWN_POSE=1
uint8 TRIGGER_DEADLINE=2
uint8 trigger
