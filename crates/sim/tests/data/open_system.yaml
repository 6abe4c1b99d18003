# Three agents; a fourth joins at 2 s behind a0 and a0 leaves at 4 s (the paper's open system).
name: open_system
duration_s: 6.0
dt: 0.01
seed: 3
params: {b: 0.2, gamma: 124.0, omega_core: 6768.0, mu: 0.4, sigma: 0.4, kappa: 0.0, c1: 160000.0, c2: 5000.0, lift: 1870.0, upwash_gain: 0.01, v_min: 0.01, v_max: 2.0, omega_max: 1.0}
controller: {epsilon: 0.2, theta_g: 0.0, rho: 0.0, solver: active_set, neighbour_speed: isolated_optimum}
line_abreast: {count: 3, spacing_m: 0.5, jitter_x_m: 0.02}
agents:
  - {id: late, x: 0.4, y: -0.9, join_s: 2.0, params: {c1: 150000.0}}
leave:
  - {id: a0, at_s: 4.0}
