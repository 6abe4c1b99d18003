# A crazyswarm2 (1.0.5) crazyflies.yaml for flying anseroids, laid out as crazyswarm2's own
# crazyflie/config/crazyflies.yaml so a lab can diff the two. Hand it to crazyswarm2
# (`ros2 launch crazyflie launch.py crazyflies_yaml_file:=.../crazyflies_lab.yaml`) and point a
# fleet file at it (`crazyflies: crazyflies_lab.yaml` instead of the inline drones).
# What differs from the sample, and why:
# - five drones cf1..cf5 where config/fleet_testbed5.yaml has them, and a spare cf6 (disabled);
# - stabilizer.controller 1 (PID): it tracks every setpoint type the bridge can stream; the
#   sample's Mellinger (2) tracks only full state (`lab.setpoint: full_state`, the default), and
#   the bridge refuses it for velocity_world/hover before take-off;
# - /<name>/pose logged at 100 Hz (the sample: 10): the bridge flies by it;
#   status at 2 Hz: battery voltage for the bridge's low-battery rule;
# - a virtual object `obstacle` (type marker, connection: none), disabled: enable it, and
#   give it a rigid body in motion capture, to have crazyswarm2 track something that flies not.
# Read by crates/fleet's tests (the registry loads it and finds nothing crazyswarm2 lacks).
fileversion: 3

robots:
  cf1:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E701
    initial_position: [0.0, -1.0, 0.0]
    type: cf21  # see robot_types
  cf2:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E702
    initial_position: [0.01, -0.5, 0.0]
    type: cf21
  cf3:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E703
    initial_position: [-0.01, 0.0, 0.0]
    type: cf21
  cf4:
    enabled: true
    uri: radio://0/90/2M/E7E7E7E704
    initial_position: [0.015, 0.5, 0.0]
    type: cf21
  cf5:
    enabled: true
    uri: radio://0/90/2M/E7E7E7E705
    initial_position: [-0.005, 1.0, 0.0]
    type: cf21
  cf6:
    enabled: false
    uri: radio://1/100/2M/E7E7E7E706
    initial_position: [-0.5, 0.0, 0.0]
    type: cf21_mocap_deck
    # firmware_params:
    #   kalman:
    #     pNAcc_xy: 1.0 # default 0.5
    # reference_frame: "odom_cf6" # use a custom reference frame if no global coordinate system is available
  obstacle:
    enabled: false
    id: 255  # the drones' firmware knows it by this number
    initial_position: [2.0, 0.0, 0.0]
    type: marker

# Definition of the various robot types
robot_types:
  cf21:
    motion_capture:
      tracking: "librigidbodytracker" # one of "vendor", "librigidbodytracker"
      # only if librigidbodytracker; see motion_capture.yaml
      marker: default_single_marker
      dynamics: default
    big_quad: false
    battery:
      voltage_warning: 3.8  # V
      voltage_critical: 3.7 # V, the bridge lands a drone that stays below it

  cf21_mocap_deck:
    motion_capture:
      tracking: "librigidbodytracker" # one of "vendor", "librigidbodytracker"
      # only if librigidbodytracker; see motion_capture.yaml
      marker: mocap_deck
      dynamics: default
    big_quad: false
    battery:
      voltage_warning: 3.8  # V
      voltage_critical: 3.7 # V

  # Just a marker to track, not a robot to connect to (robots of this type: an id, no uri)
  marker:
    connection: none
    motion_capture:
      tracking: "librigidbodytracker"
      marker: default_single_marker
      dynamics: default

# global settings for all robots
all:
  # firmware logging for all drones (use robot_types/type_name to set per type, or
  # robots/drone_name to set per drone)
  firmware_logging:
    enabled: true
    default_topics:
      # remove to disable default topic
      pose:
        frequency: 100 # Hz (the firmware's fastest log period is 10 ms); the bridge flies by /<name>/pose
      status:
        frequency: 2 # Hz
  # firmware parameters for all drones (use robot_types/type_name to set per type, or
  # robots/drone_name to set per drone)
  firmware_params:
    commander:
      enHighLevel: 1
    stabilizer:
      estimator: 2 # 1: complementary, 2: kalman
      controller: 1 # 1: PID (every setpoint type), 2: mellinger (full state only)
    locSrv:
      extPosStdDev: 1.0e-3 # the sample writes 1e-3, a string to YAML 1.1 readers (PyYAML)
      extQuatStdDev: 0.5e-1
  # reference frame for on-board state-estimate of all drones (use robot_types/type_name to set per type, or
  # robots/drone_name to set per drone)
  reference_frame: "world"
  broadcasts:
    num_repeats: 15 # number of times broadcast commands are repeated
    delay_between_repeats_ms: 1 # delay in milliseconds between individual repeats
