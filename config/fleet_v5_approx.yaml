# Five Crazyflies placed in a rough V, the paper's convergence claim (Theorem 2; Section I:
# "UAVs initialized in an approximate V or echelon formation will converge"), flown by the ROS 2
# node graph. The same start as the offline config/v5_approx.yaml; the lab's own robots can be
# placed the same way.
fleet:
  name: v5_approx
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
controller:
  # The paper's own controller, as config/v5_approx.yaml flies it (the claim is the paper's):
  # rho = 0, one step, every wake in E, none of the one controller's additions.
  epsilon: 0.2
  theta_g: 0.0
  rho: 0.0
  solver: clarabel
  neighbour_speed: isolated_optimum
  horizon_s: null
  seat_target: null
  seat_seeking: null
  heading_hold_s: null
  separation: null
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
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, 0.0, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [-0.3, 0.35, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [-0.3, -0.45, 0.0], type: cf21}
  cf4: {enabled: true, uri: "radio://0/90/2M/E7E7E7E704", initial_position: [-0.65, 0.8, 0.0], type: cf21}
  cf5: {enabled: true, uri: "radio://0/90/2M/E7E7E7E705", initial_position: [-0.75, -0.75, 0.0], type: cf21}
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
