description: a coilable mast deploys along a helix (half a turn, rising 0.15 m)
robot: panda
path:
  type: screw
  axis_point: [0.45, 0.0, 0.25]
  axis_direction: [0.0, 0.0, 1.0]
  start_point: [0.45, -0.12, 0.25]
  pitch_m_per_rev: 0.30
  sweep_deg: 180
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 25
