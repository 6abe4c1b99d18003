# Loads (every key is fileversion 3's), but crazyswarm2 1.0.5 cannot run it as its
# crazyflies.yaml with the bridge flying through it: cf1 leaves out `enabled`, nothing sets
# firmware_logging.enabled, cf2's type has no motion_capture, cf3's type tracks with
# librigidbodytracker without a marker. The controller is Mellinger: fine for full_state
# setpoints, refused by the bridge for velocity setpoints (not a crazyswarm2 gap).
fileversion: 3
robots:
  cf1: {uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [0.0, 0.5, 0.0], type: bare}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [0.0, 1.0, 0.0], type: no_marker}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
  bare:
    battery: {voltage_warning: 3.8, voltage_critical: 3.7}
  no_marker:
    motion_capture: {tracking: librigidbodytracker, dynamics: default}
all:
  firmware_params:
    stabilizer: {controller: 2}
