description: a panel swings 60 deg on its hinge, latches, then slides out 0.12 m
robot: panda
path:
  type: compound
  stages:
    - type: hinge
      axis_point: [0.40, 0.20, 0.35]
      axis_direction: [0.0, 0.0, 1.0]
      start_point: [0.40, -0.02, 0.35]
      sweep_deg: 60
    - type: slide
      start: [0.0, 0.0, 0.0]
      direction: [0.0, 1.0, 0.0]
      length_m: 0.12
latch_release_force_n: 5.0
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 25
