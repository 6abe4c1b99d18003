# The paper's Crazyflie experiment (Section V-C): 5 drones in a line 0.5 m apart.
# The controller of flock11 (Table II; rho, horizon, accel_max and seat_target explained there),
# tuned for the experiment's quick V (issue 12: the paper sees it "when the front agent has
# moved only 0.5 m", clear by 2 m): rho = -10 (each drone gains upwash 2.5x as fast as in
# flock11), accel_max = 3 m/s^2 (so the speed can follow that demand), horizon_s = 1.0,
# seat_target = 0.9. The edges fall back first and a V forms in 12 of seeds 1-12 at 2.5-4.0 s
# (the front agent has flown 1.0-1.7 m; 36 of 36 in seeds 13-48, all by 4 s), every follower
# saving 12-16 % of its drag and keeping within +-25 % of the leader's speed 94.7-99.4 % of the
# time after. With flock11's settings (rho -4, accel_max 1.5, horizon 0.5, seat target 0.85)
# the V took 5.0-12.5 s (2.1-5.2 m); these settings do not carry over to 11 agents (0-2 V in
# 12 there), see VSOON.md.
name: testbed5
duration_s: 20.0
dt: 0.01
seed: 7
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
controller:
  epsilon: 0.2
  theta_g: 0.0
  rho: -10.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 1.0
  seat_target: 0.9
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
