# testbed5 against a mock that behaves like a crazyswarm2 lab (mock.firmware), with its poses
# from motion capture (/poses, as config/fleet_mocap.yaml): each
# drone runs the controller its lab entry sets and tracks only what that controller tracks,
# with a second-order velocity response that overshoots, answers the server's parameter
# service, and comes up after its link does. Same flock, same settings as
# config/fleet_testbed5.yaml, of which the rest of this header is a copy.
#
# Five Crazyflies 0.5 m apart, as in the paper's experiment, flown by the ROS 2 node graph.
# Swap `backend: mock` for `crazyswarm2` (a running crazyswarm2 server) or `crazyflie`
# (direct radio) to fly real drones; nothing else changes.
# No `controller:` section: the one controller, the same for every fleet (docs/model.md, "The
# one controller"; each controller slews from its own last command within params.accel_max).
# A V behind the centre drone cf3 forms a few seconds after take-off (docs/arena.md), inside a
# 4 m x 4 m net: the model frame moves with the flock (lab.frame). The controllers keep the
# drones 0.35 m apart; the bridge's guard (lab.separation_m) is the last line of defence.
fleet:
  name: testbed5_firmware
  backend: mock
  rate_hz: 100
  pose_timeout_s: 0.5
  pose_source: mocap         # /poses NamedPoseArray at 120 Hz, 5 ms latency (mock below)
  pose_frame_id: world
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
  # A common Crazyflie net, 4 m x 4 m x 2 m: the bridge's geofence (drones are held at its
  # edge, and land if they get more than margin_m outside).
  arena:
    min: [-2.0, -2.0, 0.0]
    max: [2.0, 2.0, 2.0]
  # The model plane slides along theta_g at the flock's own speed (the treadmill): the flock
  # flies its formation for as long as it likes and stays near the arena's centre. `fixed`
  # flies it straight through the lab instead (it then needs a 15 m long hall for 30 s).
  frame: moving
  # Full-state setpoints (cmd_full_state): every firmware controller tracks them, so do
  # crazyswarm2 before 1.0.4 and its sim backend; `velocity_world` needs PID and >= 1.0.4.
  setpoint: full_state
mock:
  tau_s: 0.2
  pose_rate_hz: 120   # motion capture
  noise_m: 0.0005     # ±0.5 mm, a calibrated Vicon/OptiTrack
  latency_s: 0.005
  drop_rate: 0.0
  seed: 1
  firmware:
    natural_hz: 1.3   # second-order velocity response, ~9 % overshoot at damping 0.6
    damping: 0.6
    server_start: per_drone
    connect_s: 0.3
# crazyswarm2's crazyflies.yaml (fileversion 3, as crazyswarm2 1.0.5 reads it; a lab can point
# `crazyflies:` at its own file instead, see config/crazyflies_lab.yaml)
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, -1.0, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [0.01, -0.5, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [-0.01, 0.0, 0.0], type: cf21}
  cf4: {enabled: true, uri: "radio://0/90/2M/E7E7E7E704", initial_position: [0.015, 0.5, 0.0], type: cf21}
  cf5: {enabled: true, uri: "radio://0/90/2M/E7E7E7E705", initial_position: [-0.005, 1.0, 0.0], type: cf21}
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
