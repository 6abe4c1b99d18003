# Expected: field `robots.cf1.id`: only a virtual object has an id.
fileversion: 3
robots:
  cf1: {enabled: true, id: 7, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
all:
  firmware_logging: {enabled: true, default_topics: {pose: {frequency: 10}}}
  firmware_params: {stabilizer: {controller: 1}}
