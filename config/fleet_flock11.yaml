# The paper's 11-agent Crazyswarm run (Sec. V-C, Fig. 5) through the ROS 2 node graph: 11
# Crazyflies line abreast, the one controller (no `controller:` section), in a 4 m x 4 m net with the
# model frame moving (lab.frame) and the model scaled 0.7 into the lab (lab.scale). The
# initial x offsets are config/flock11.yaml's seed-2 jitter, scaled.
#   cargo run --release -- launch config/fleet_flock11.yaml --duration 60
# docs/arena.md ("Time to the V", fleet_flock11 through the graph) has its measured V rate.
fleet:
  name: flock11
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
  # 11 drones 0.5 model m apart span 5 m: at 0.7 lab m per model m the line abreast is 3.5 m
  # wide and the V (2.2 model m either side of its leader) 3.1 m, inside a 4 m net.
  scale: 0.7
  flight_height_m: 0.5
  takeoff_s: 2.0
  # the model's closest pair offline is 0.42 model m = 0.30 lab m: a 0.25 m guard leaves it be
  separation_m: 0.25
  arena:
    min: [-2.0, -2.0, 0.0]
    max: [2.0, 2.0, 2.0]
  frame: moving
  # Velocity setpoints (PID labs): the 11-drone V through the in-process graph is marginal
  # (V at 16 s with τ = 0.2 s, fragmented at τ = 0.22 s) and full state's position term tips it
  # over (fragmented at τ 0.18–0.22 s); testbed5 flies full state.
  setpoint: velocity_world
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
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.00034, -1.75, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [0.0025, -1.4, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [0.00123, -1.05, 0.0], type: cf21}
  cf4: {enabled: true, uri: "radio://0/80/2M/E7E7E7E704", initial_position: [-0.00338, -0.7, 0.0], type: cf21}
  cf5: {enabled: true, uri: "radio://0/80/2M/E7E7E7E705", initial_position: [-0.0019, -0.35, 0.0], type: cf21}
  cf6: {enabled: true, uri: "radio://0/80/2M/E7E7E7E706", initial_position: [0.00332, 0.0, 0.0], type: cf21}
  cf7: {enabled: true, uri: "radio://0/90/2M/E7E7E7E707", initial_position: [0.00213, 0.35, 0.0], type: cf21}
  cf8: {enabled: true, uri: "radio://0/90/2M/E7E7E7E708", initial_position: [-0.00279, 0.7, 0.0], type: cf21}
  cf9: {enabled: true, uri: "radio://0/90/2M/E7E7E7E709", initial_position: [0.00258, 1.05, 0.0], type: cf21}
  cf10: {enabled: true, uri: "radio://0/90/2M/E7E7E7E70A", initial_position: [0.00247, 1.4, 0.0], type: cf21}
  cf11: {enabled: true, uri: "radio://0/90/2M/E7E7E7E70B", initial_position: [0.00054, 1.75, 0.0], type: cf21}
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
      controller: 1  # 1: PID, the one that tracks velocity setpoints (2: Mellinger does not)
    locSrv: {extPosStdDev: 1.0e-3, extQuatStdDev: 0.05}
  reference_frame: world
  broadcasts: {num_repeats: 15, delay_between_repeats_ms: 1}
