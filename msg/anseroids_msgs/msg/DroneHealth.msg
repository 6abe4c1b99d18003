# Health of one physical or simulated drone as seen by the fleet bridge.
std_msgs/Header header

# Drone name (e.g. "cf1").
string drone_id

uint8 STATE_IDLE=0
uint8 STATE_TAKING_OFF=1
uint8 STATE_HOVERING=2
uint8 STATE_FLYING=3
uint8 STATE_LANDING=4
uint8 STATE_LANDED=5
uint8 STATE_EMERGENCY=6
uint8 STATE_FAILED=7
uint8 state

# Battery voltage, V.
float32 battery_voltage
# True while the radio link delivers packets.
bool link_ok
# Time since the last velocity command was sent to the drone, s.
float64 last_command_age_s
# Human-readable reason for the current state ("" if nominal).
string reason

# Counts over the run of what the bridge refused or cut:
# commands a limit (speed, turn rate, speed change, lab speed) changed,
uint32 limited_commands
# commands from a second writer on the drone's cmd_vel topic (dropped),
uint32 intruder_commands
# implausible poses (outside the arena, impossible jumps; dropped),
uint32 outlier_poses
# poses from a second publisher on the drone's pose topic (dropped).
uint32 impostor_poses

# Poses of this drone the bridge accepted per second over the last second, Hz (NaN until a
# second has passed); fleet.pose_rate_warn_hz / pose_rate_min_hz judge it.
float64 pose_rate_hz
