# Expected: field `robots.cf1.reference_frame`: needs fileversion 3.
fileversion: 1
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21, reference_frame: odom_cf1}
robot_types:
  cf21:
    motion_capture: {enabled: true, marker: default_single_marker, dynamics: default}
all:
  firmware_logging: {enabled: true, default_topics: {pose: {frequency: 10}}}
  firmware_params: {stabilizer: {controller: 1}}
