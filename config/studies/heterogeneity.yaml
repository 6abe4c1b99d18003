# Heterogeneity (issue 16; the paper's Sec. "On Heterogeneity": with the slowest agents in
# front "the faster agents in the rear ... fly slower" and every agent gains). testbed5's five
# drones (config/testbed5.yaml) with its former controller (pinned below, see why), started in v5_approx's approximate V so that
# each seat's agent is chosen: p0 in front, p1/p2 the inner seats, p3/p4 the outer ones.
# The study (crates/paper/src/studies/heterogeneity.rs) flies it as it stands (homogeneous)
# and with a spread in C1, C2 (isolated v* from 0.9x to 1.1x) or L (0.8x to 1.2x), the
# slowest (heaviest) agents in front or the fastest (lightest), and compares each seat's
# energy saving over the last 5 s. Run it alone with
# `anseroids sim config/studies/heterogeneity.yaml`.
name: heterogeneity
duration_s: 25.0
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
  # Pinned (issue 23): this study tests the paper's own claim (Sec. "On Heterogeneity")
  # about its constraint-driven controller, where each agent's speed and seat follow from
  # its own cost; seat seeking assigns seats by the V order an agent sees instead, so the
  # study keeps testbed5's former settings, none of seat seeking, heading hold or
  # separation rows.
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
agents:
  - {id: p0, x: 0.0, y: 0.0}
  - {id: p1, x: -0.3, y: 0.35}
  - {id: p2, x: -0.3, y: -0.45}
  - {id: p3, x: -0.65, y: 0.8}
  - {id: p4, x: -0.75, y: -0.75}
