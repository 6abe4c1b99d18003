# The paper's two-agent simulation (Section V-B): two RQ-11 Ravens line abreast, 1.4 m apart,
# kappa = 0.25, 20 s. Parameters from the paper; mu, sigma, epsilon, theta_g, dt and the
# upwash calibration are ours (docs/model.md, "Parameters").
name: pair
duration_s: 20.0
dt: 0.01
seed: 1
params:
  b: 0.7            # m, half of the 1.4 m span
  gamma: 1.24       # m^2/s, Kutta-Joukowski at 9 m/s
  omega_core: 67.68 # 1/s, so that r* = sqrt(gamma / (2 pi omega_core)) = 0.054 m
  mu: 1.4           # m, wake peak one span behind
  sigma: 0.9         # m
  kappa: 0.25       # 1/m
  c1: 0.005         # N s^2/m^2
  c2: 95.0          # N m^2/s^2
  lift: 18.7        # N
  upwash_gain: 0.12
  v_min: 8.0        # m/s
  v_max: 16.0       # m/s
  omega_max: 1.0    # rad/s
controller:
  # The paper's own controller (a variant of the one controller, studied here): rho = 0,
  # a one-step look-ahead, every wake in E, no seat target, seat seeking, heading hold or
  # separation rows.
  epsilon: 0.2      # rad
  theta_g: 0.0      # rad
  rho: 0.0
  solver: clarabel
  neighbour_speed: isolated_optimum
  horizon_s: null
  seat_target: null
  seat_seeking: null
  heading_hold_s: null
  separation: null
line_abreast:
  count: 2
  spacing_m: 1.4
  jitter_x_m: 0.05
