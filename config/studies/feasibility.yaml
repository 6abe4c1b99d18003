# Feasible parameters (issue 16; the paper's conclusion: "the parameter ranges that make
# flocking feasible", Theorem 2). testbed5's five drones (config/testbed5.yaml) and its former
# controller (pinned below, see why),
# flown 15 s. The study (crates/paper/src/studies/feasibility.rs) maps two slices, each cell
# over seeds 1-3: (b, kappa), with the line's spacing kept at 2.5 b, and (Gamma/Omega,
# mu/sigma), Omega and sigma varied with Gamma and mu as here; in each cell it also checks
# whether Theorem 2's equilibrium exists (a y > sqrt(2) b behind the leader's wake peak where
# dE/dy = 0 and E < 0). Run it alone with `anseroids sim config/studies/feasibility.yaml`.
name: feasibility
duration_s: 15.0
dt: 0.01
seed: 1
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
  # Pinned (issue 23): this study reads the paper's own mechanism, Theorem 2's equilibrium
  # (a seat where dE/dy = 0 behind the leader's wake) against whether the V emerges from
  # the agents' own cost alone, so it keeps the constraint-driven controller without our
  # additions: testbed5's former settings, none of seat seeking (which sends an agent to
  # its seat by the V order it sees, equilibrium or not), heading hold or separation rows.
  epsilon: 0.2
  theta_g: 0.0
  rho: -10.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 1.0
  seat_target: 0.9
  seat_seeking: null
  heading_hold_s: null
  separation: null
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
