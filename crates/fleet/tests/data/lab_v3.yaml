# fileversion 3, shaped as crazyswarm2 1.0.5's sample crazyflies.yaml: motion_capture.tracking
# and reference_frame (on all, a type or a robot). `wall` and `box` are virtual objects
# (connection: none on their type): an id, no uri, never connected; `box` is disabled.
fileversion: 3

robots:
  cf231:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E7E7
    initial_position: [0.0, 0.0, 0.0]
    type: cf21  # see robot_types
    reference_frame: "world"
  cf5:
    enabled: false
    uri: radio://0/80/2M/E7E7E7E705
    initial_position: [0.0, -0.5, 0.0]
    type: cf21
  wall:
    enabled: true
    initial_position: [1.5, 0.25, 0.5]
    type: marker
    id: 200
  box:
    enabled: false
    initial_position: [-1.0, 0.0, 0.0]
    type: vendor_body
    id: 201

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
    firmware_logging:
      enabled: true
      default_topics:
        pose:
          frequency: 100 # Hz
    reference_frame: "world"
  marker:
    connection: none
    motion_capture:
      tracking: "librigidbodytracker"
      marker: default_single_marker
      dynamics: default
  vendor_body:
    connection: none
    motion_capture:
      tracking: "vendor"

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
