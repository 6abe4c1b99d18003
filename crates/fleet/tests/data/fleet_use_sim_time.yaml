# A valid fleet file whose nodes run on /clock (sim time).
fleet: {name: bad, backend: mock, use_sim_time: true}
params: {b: 0.2, gamma: 124.0, omega_core: 6768.0, mu: 0.4, sigma: 0.26, kappa: 0.0, c1: 160000.0,
         c2: 5000.0, lift: 1870.0, upwash_gain: 0.01, v_min: 0.01, v_max: 2.0, omega_max: 1.0}
controller: {epsilon: 0.2, theta_g: 0.0, rho: 0.0}
lab: {flight_height_m: 0.5, separation_m: 0.3, geofence: {min: [-2.0, -2.0, 0.0], max: [4.0, 2.0, 1.5]}}
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, -0.5, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [0.0, 0.0, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [0.0, 0.5, 0.0], type: cf21}
robot_types:
  cf21: {battery: {voltage_warning: 3.8, voltage_critical: 3.7}}
