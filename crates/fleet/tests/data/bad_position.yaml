fileversion: 3
robots:
  cf1:
    enabled: true
    uri: radio://0/80/2M/E7E7E7E701
    initial_position: [0.0, .nan, 0.0]
    type: cf21
robot_types:
  cf21: {}
