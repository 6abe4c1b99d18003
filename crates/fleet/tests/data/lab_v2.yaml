# fileversion 2, shaped as crazyswarm2's sample crazyflies.yaml from #678 (May 2025) until
# fileversion 3: motion_capture.tracking (librigidbodytracker | vendor), no reference_frame.
fileversion: 2
robots:
  cf231:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E7E7
    initial_position: [0.0, 0.0, 0.0]
    type: cf21  # see robot_types
    firmware_logging:
      enabled: true
      custom_topics:
        topic_name3:
          frequency: 1
          vars: ["acc.x", "acc.y"]
  cf5:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E705
    initial_position: [0.0, -0.5, 0.0]
    type: cf21_mocap_deck
robot_types:
  cf21:
    motion_capture:
      tracking: "librigidbodytracker" # one of "vendor", "librigidbodytracker"
      marker: default_single_marker
      dynamics: default
    big_quad: false
    battery:
      voltage_warning: 3.8  # V
      voltage_critical: 3.7 # V
  cf21_mocap_deck:
    motion_capture:
      tracking: "vendor"  # marker and dynamics are librigidbodytracker's only
    big_quad: false
    battery:
      voltage_warning: 3.8
      voltage_critical: 3.6
    firmware_params:
      kalman:
        pNAcc_xy: 1.0
all:
  firmware_logging:
    enabled: true
    default_topics:
      pose:
        frequency: 10 # Hz
      status:
        frequency: 1 # Hz
  firmware_params:
    commander:
      enHighLevel: 1
    stabilizer:
      estimator: 2
      controller: 1 # 1: PID, 2: mellinger
  broadcasts:
    num_repeats: 15
    delay_between_repeats_ms: 1
