description: a telescopic mast slides out along a straight rail
robot: panda
path:
  type: slide
  start: [0.35, -0.15, 0.30]
  direction: [0.3, 0.6, 0.4]
  length_m: 0.30
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 20
