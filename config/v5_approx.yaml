# The paper's convergence claim (Theorem 2, Section I: "UAVs initialized in an approximate V
# or echelon formation will converge"): 5 agents at the testbed scale (Table II parameters, as
# testbed5) start in a rough V — followers 0.3–0.75 m behind, 0.35–0.8 m to the side — and
# must keep a V with every follower in a wake seat near (−μ, ±2b) of its leader.
name: v5_approx
duration_s: 30.0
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
controller:
  # The paper's own controller (a variant of the one controller, studied here): rho = 0,
  # a one-step look-ahead, every wake in E, no seat target, seat seeking, heading hold or
  # separation rows.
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
agents:
  - {id: lead, x: 0.0, y: 0.0}
  - {id: l1, x: -0.3, y: 0.35}
  - {id: r1, x: -0.3, y: -0.45}
  - {id: l2, x: -0.65, y: 0.8}
  - {id: r2, x: -0.75, y: -0.75}
