# Lab file in the layout of crazyswarm2's crazyflie/config/crazyflies.yaml (fileversion 3),
# including keys the bridge ignores (firmware_params, firmware_logging, motion_capture, ...);
# `obstacle` is a virtual object (its type has connection: none): an id, no uri.
fileversion: 3

robots:
  cf231:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E7E7
    initial_position: [0.0, 0.0, 0.0]
    type: cf21  # see robot_types
    # firmware_params:
    #   kalman:
    #     pNAcc_xy: 1.0 # default 0.5
  cf5:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E705
    initial_position: [0.5, -0.5, 0.0]
    type: cf21_mocap_deck
    battery:
      voltage_critical: 3.5 # V, this drone's pack is old
    firmware_logging:
      enabled: true
      custom_topics:
        topic_name3:
          frequency: 1
          vars: ["acc.x", "acc.y"]
  cf6:
    enabled: false
    uri: radio://1/90/2M/E7E7E7E706
    initial_position: [1.0, -0.5, 0.0]
    type: cf21
  obstacle:
    enabled: true
    id: 255
    initial_position: [0, 0, 0]
    type: marker

robot_types:
  cf21:
    motion_capture:
      tracking: librigidbodytracker
      marker: default_single_marker
      dynamics: default
    big_quad: false
    battery:
      voltage_warning: 3.8  # V
      voltage_critical: 3.7 # V
  cf21_mocap_deck:
    motion_capture:
      tracking: librigidbodytracker
      marker: mocap_deck
      dynamics: default
    big_quad: false
    battery:
      voltage_warning: 3.8
      voltage_critical: 3.7
  marker:
    connection: none
    motion_capture:
      tracking: librigidbodytracker
      marker: default_single_marker
      dynamics: default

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
      estimator: 2 # 1: complementary, 2: kalman
      controller: 1 # 1: PID, 2: mellinger
    locSrv:
      extPosStdDev: 1e-3
      extQuatStdDev: 0.5e-1
  reference_frame: "world"
  broadcasts:
    num_repeats: 15
    delay_between_repeats_ms: 1
