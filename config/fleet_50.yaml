# Fifty Crazyflies 0.5 m apart in a line abreast (24.5 m wide), flown by the ROS 2 node graph
# with the one controller (no `controller:` section; docs/model.md): config/fleet_31.yaml's
# settings at the scale benchmark's largest size. Five radios of ten drones, as a lab splits a
# fleet this size. The arena is a 12 m x 30 m hall: the line needs 24.5 m across; the model
# frame moves with the flock (lab.frame).
# Offline the one controller forms one V from a line of 50 (docs/robustness.md, `anseroids
# robustness --family "line 50"`). On 2 cores the node graph does not keep up at 50 drones, even
# composed with the pose view (docs/benchmarks.md, "Composed"): fly it on more cores or hosts.
fleet:
  name: fleet50
  backend: mock
  rate_hz: 100
  pose_timeout_s: 0.5
params:
  b: 0.2
  gamma: 124.0
  omega_core: 6768.0
  mu: 0.4
  sigma: 0.26
  kappa: 0.0
  c1: 160000.0
  c2: 5000.0
  lift: 1870.0
  upwash_gain: 0.01
  v_min: 0.01
  v_max: 2.0
  omega_max: 1.0
  accel_max: 3.0
lab:
  flight_height_m: 0.5
  takeoff_s: 2.0
  separation_m: 0.3   # the bridge keeps drones this far apart (centre to centre; 0 = off)
  # A 12 m x 30 m x 2 m hall: the bridge's geofence (drones are held at its edge, and land
  # if they get more than margin_m outside).
  arena:
    min: [-6.0, -15.0, 0.0]
    max: [6.0, 15.0, 2.0]
  # The model plane slides along theta_g at the flock's own speed (the treadmill): the flock
  # flies its formation for as long as it likes and stays near the arena's centre. `fixed`
  # flies it straight through the lab instead.
  frame: moving
  # Full-state setpoints (cmd_full_state): every firmware controller tracks them, so do
  # crazyswarm2 before 1.0.4 and its sim backend; `velocity_world` needs PID and >= 1.0.4.
  setpoint: full_state
mock:
  tau_s: 0.2
  pose_rate_hz: 100
  noise_m: 0.0
  latency_s: 0.0
  drop_rate: 0.0
  seed: 1
# crazyswarm2's crazyflies.yaml (fileversion 3, as crazyswarm2 1.0.5 reads it; a lab can point
# `crazyflies:` at its own file instead, see config/crazyflies_lab.yaml)
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [-0.0, -12.25, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [-0.007, -11.75, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [0.004, -11.25, 0.0], type: cf21}
  cf4: {enabled: true, uri: "radio://0/80/2M/E7E7E7E704", initial_position: [-0.008, -10.75, 0.0], type: cf21}
  cf5: {enabled: true, uri: "radio://0/80/2M/E7E7E7E705", initial_position: [-0.001, -10.25, 0.0], type: cf21}
  cf6: {enabled: true, uri: "radio://0/80/2M/E7E7E7E706", initial_position: [0.014, -9.75, 0.0], type: cf21}
  cf7: {enabled: true, uri: "radio://0/80/2M/E7E7E7E707", initial_position: [-0.012, -9.25, 0.0], type: cf21}
  cf8: {enabled: true, uri: "radio://0/80/2M/E7E7E7E708", initial_position: [-0.005, -8.75, 0.0], type: cf21}
  cf9: {enabled: true, uri: "radio://0/80/2M/E7E7E7E709", initial_position: [0.005, -8.25, 0.0], type: cf21}
  cf10: {enabled: true, uri: "radio://0/80/2M/E7E7E7E70A", initial_position: [-0.012, -7.75, 0.0], type: cf21}
  cf11: {enabled: true, uri: "radio://1/90/2M/E7E7E7E70B", initial_position: [-0.01, -7.25, 0.0], type: cf21}
  cf12: {enabled: true, uri: "radio://1/90/2M/E7E7E7E70C", initial_position: [0.01, -6.75, 0.0], type: cf21}
  cf13: {enabled: true, uri: "radio://1/90/2M/E7E7E7E70D", initial_position: [0.014, -6.25, 0.0], type: cf21}
  cf14: {enabled: true, uri: "radio://1/90/2M/E7E7E7E70E", initial_position: [-0.005, -5.75, 0.0], type: cf21}
  cf15: {enabled: true, uri: "radio://1/90/2M/E7E7E7E70F", initial_position: [-0.009, -5.25, 0.0], type: cf21}
  cf16: {enabled: true, uri: "radio://1/90/2M/E7E7E7E710", initial_position: [0.014, -4.75, 0.0], type: cf21}
  cf17: {enabled: true, uri: "radio://1/90/2M/E7E7E7E711", initial_position: [-0.005, -4.25, 0.0], type: cf21}
  cf18: {enabled: true, uri: "radio://1/90/2M/E7E7E7E712", initial_position: [0.003, -3.75, 0.0], type: cf21}
  cf19: {enabled: true, uri: "radio://1/90/2M/E7E7E7E713", initial_position: [0.003, -3.25, 0.0], type: cf21}
  cf20: {enabled: true, uri: "radio://1/90/2M/E7E7E7E714", initial_position: [0.004, -2.75, 0.0], type: cf21}
  cf21: {enabled: true, uri: "radio://2/100/2M/E7E7E7E715", initial_position: [0.012, -2.25, 0.0], type: cf21}
  cf22: {enabled: true, uri: "radio://2/100/2M/E7E7E7E716", initial_position: [0.014, -1.75, 0.0], type: cf21}
  cf23: {enabled: true, uri: "radio://2/100/2M/E7E7E7E717", initial_position: [0.006, -1.25, 0.0], type: cf21}
  cf24: {enabled: true, uri: "radio://2/100/2M/E7E7E7E718", initial_position: [0.01, -0.75, 0.0], type: cf21}
  cf25: {enabled: true, uri: "radio://2/100/2M/E7E7E7E719", initial_position: [0.009, -0.25, 0.0], type: cf21}
  cf26: {enabled: true, uri: "radio://2/100/2M/E7E7E7E71A", initial_position: [0.004, 0.25, 0.0], type: cf21}
  cf27: {enabled: true, uri: "radio://2/100/2M/E7E7E7E71B", initial_position: [-0.002, 0.75, 0.0], type: cf21}
  cf28: {enabled: true, uri: "radio://2/100/2M/E7E7E7E71C", initial_position: [-0.008, 1.25, 0.0], type: cf21}
  cf29: {enabled: true, uri: "radio://2/100/2M/E7E7E7E71D", initial_position: [-0.007, 1.75, 0.0], type: cf21}
  cf30: {enabled: true, uri: "radio://2/100/2M/E7E7E7E71E", initial_position: [0.013, 2.25, 0.0], type: cf21}
  cf31: {enabled: true, uri: "radio://3/110/2M/E7E7E7E71F", initial_position: [0.006, 2.75, 0.0], type: cf21}
  cf32: {enabled: true, uri: "radio://3/110/2M/E7E7E7E720", initial_position: [-0.012, 3.25, 0.0], type: cf21}
  cf33: {enabled: true, uri: "radio://3/110/2M/E7E7E7E721", initial_position: [0.012, 3.75, 0.0], type: cf21}
  cf34: {enabled: true, uri: "radio://3/110/2M/E7E7E7E722", initial_position: [-0.007, 4.25, 0.0], type: cf21}
  cf35: {enabled: true, uri: "radio://3/110/2M/E7E7E7E723", initial_position: [0.006, 4.75, 0.0], type: cf21}
  cf36: {enabled: true, uri: "radio://3/110/2M/E7E7E7E724", initial_position: [-0.001, 5.25, 0.0], type: cf21}
  cf37: {enabled: true, uri: "radio://3/110/2M/E7E7E7E725", initial_position: [-0.007, 5.75, 0.0], type: cf21}
  cf38: {enabled: true, uri: "radio://3/110/2M/E7E7E7E726", initial_position: [-0.009, 6.25, 0.0], type: cf21}
  cf39: {enabled: true, uri: "radio://3/110/2M/E7E7E7E727", initial_position: [0.002, 6.75, 0.0], type: cf21}
  cf40: {enabled: true, uri: "radio://3/110/2M/E7E7E7E728", initial_position: [-0.003, 7.25, 0.0], type: cf21}
  cf41: {enabled: true, uri: "radio://4/120/2M/E7E7E7E729", initial_position: [0.004, 7.75, 0.0], type: cf21}
  cf42: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72A", initial_position: [0.006, 8.25, 0.0], type: cf21}
  cf43: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72B", initial_position: [0.01, 8.75, 0.0], type: cf21}
  cf44: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72C", initial_position: [0.011, 9.25, 0.0], type: cf21}
  cf45: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72D", initial_position: [0.004, 9.75, 0.0], type: cf21}
  cf46: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72E", initial_position: [0.014, 10.25, 0.0], type: cf21}
  cf47: {enabled: true, uri: "radio://4/120/2M/E7E7E7E72F", initial_position: [-0.0, 10.75, 0.0], type: cf21}
  cf48: {enabled: true, uri: "radio://4/120/2M/E7E7E7E730", initial_position: [0.012, 11.25, 0.0], type: cf21}
  cf49: {enabled: true, uri: "radio://4/120/2M/E7E7E7E731", initial_position: [0.009, 11.75, 0.0], type: cf21}
  cf50: {enabled: true, uri: "radio://4/120/2M/E7E7E7E732", initial_position: [0.01, 12.25, 0.0], type: cf21}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
    big_quad: false
    battery: {voltage_warning: 3.8, voltage_critical: 3.7}
all:
  # /<id>/pose is the on-board estimate, logged; the bridge flies by it (fastest log period 10 ms)
  firmware_logging:
    enabled: true
    default_topics:
      pose: {frequency: 100}  # Hz
      status: {frequency: 2}  # Hz, battery voltage for the bridge's low-battery rule
  firmware_params:
    commander: {enHighLevel: 1}
    stabilizer:
      estimator: 2   # 1: complementary, 2: kalman
      controller: 1  # 1: PID tracks every setpoint type; 2 Mellinger and 5 Lee full_state only
    locSrv: {extPosStdDev: 1.0e-3, extQuatStdDev: 0.05}
  reference_frame: world
  broadcasts: {num_repeats: 15, delay_between_repeats_ms: 1}
