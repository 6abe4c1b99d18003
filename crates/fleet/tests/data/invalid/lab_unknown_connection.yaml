# Expected: field `robot_types.marker.connection`: unknown variant `udp`.
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21}
  obstacle: {enabled: true, id: 255, initial_position: [1.0, 0.0, 0.0], type: marker}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
  marker:
    connection: udp
all:
  firmware_logging: {enabled: true, default_topics: {pose: {frequency: 10}}}
  firmware_params: {stabilizer: {controller: 1}}
