# Leader switching (issue 16, the paper's future work): five drones flown for 10 minutes by
# the one controller (no `controller` settings but the rule: the defaults, as testbed5 and
# flock11 fly them) with the decentralised leader-switch rule below, one setting for every
# size. The study (crates/paper/src/studies/leader_switch.rs) flies it over seeds 1-12 with
# and without the rule (and seeds 1-3 with three rules that slow the leader where it is,
# kept for comparison), and the same file at 11 and 21 agents (--set line_abreast.count=N).
# Run it alone with `anseroids sim config/studies/leader_switch.yaml`.
name: leader_switch
duration_s: 600.0
dt: 0.01
seed: 1
record_every_s: 0.1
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
  # Leader switching (crates/model/src/controller/leader_switch.rs), the peel-off: after
  # 120 s at the front with E ~ 0 (E above -0.1 W_seat, nobody ahead) an agent steps out of
  # the V at 1.2 v* (0.8 rad off theta_g, beyond the heading band, to the side with fewer
  # agents) until it is 0.8 m outside the flock, drops back at 0.6 v* until it is 0.8 m
  # behind the rearmost agent, then steps in to the seat behind the outermost agent on its
  # side (within 0.4 m), or gives up after 120 s. A free agent (at the front or without
  # upwash) turns back to theta_g, and no agent that is not yielding flies slower than
  # 0.3 v* (the wingmen would brake to v_min when the leader's wake leaves them, and C2/v^2
  # makes a second of that cost minutes of a seat). Under seat seeking a step out at 1.5 v*
  # and a drop back at 0.8 v* (the former controller's setting) keep the leaver in front: its
  # followers seek their seats behind it and slow with it (the study's test guards this).
  # The study's other variants override these settings.
  leader_switch:
    after_s: 120.0
    yield_speed: 0.6
    lead_below: 0.1
    max_yield_s: 120.0
    hold_floor: 0.3
    peel_off:
      heading: 0.8
      out_speed: 1.2
      side_m: 0.8
      behind_m: 0.8
      in_heading: 0.2
      join_m: 0.4
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
