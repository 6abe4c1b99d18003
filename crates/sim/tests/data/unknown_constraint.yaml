name: bad
duration_s: 1.0
dt: 0.01
params: {b: 0.2, gamma: 124.0, omega_core: 6768.0, mu: 0.4, sigma: 0.4, kappa: 0.0, c1: 160000.0, c2: 5000.0, lift: 1870.0, v_min: 0.01, v_max: 2.0, omega_max: 1.0}
controller: {epsilon: 0.2, theta_g: 0.0, rho: -4.0, constraint: exact}
line_abreast: {count: 3, spacing_m: 0.5}
