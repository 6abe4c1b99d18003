# Expected: field `robots.obstacle.id`: 256 does not fit the u8 crazyswarm2 reads.
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21}
  obstacle: {enabled: true, id: 256, initial_position: [1.0, 0.0, 0.0], type: marker}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
  marker:
    connection: none
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
all:
  firmware_logging: {enabled: true, default_topics: {pose: {frequency: 10}}}
  firmware_params: {stabilizer: {controller: 1}}
