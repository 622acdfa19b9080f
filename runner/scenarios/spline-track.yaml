description: a smooth 3-D curve through four points (a guide track)
robot: panda
path:
  type: spline
  points:
    - [0.35, -0.20, 0.30]
    - [0.45, -0.05, 0.38]
    - [0.55, 0.05, 0.33]
    - [0.50, 0.20, 0.42]
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 25
