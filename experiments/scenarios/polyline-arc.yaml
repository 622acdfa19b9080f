# A polyline scenario written per docs/method.md 5.1: points in the robot base frame [m];
# the point of action starts at the first point and travels toward the last. These 19
# points trace a quarter circle of radius 0.2 m in the horizontal plane z = 0.30 m
# (a 5 deg turn at each vertex). The grasp orientation is constant: the home tool orientation.
robot: panda
path:
  type: polyline
  points:
    - [0.4500, -0.2000, 0.3000]
    - [0.4674, -0.1992, 0.3000]
    - [0.4847, -0.1970, 0.3000]
    - [0.5018, -0.1932, 0.3000]
    - [0.5184, -0.1879, 0.3000]
    - [0.5345, -0.1813, 0.3000]
    - [0.5500, -0.1732, 0.3000]
    - [0.5647, -0.1638, 0.3000]
    - [0.5786, -0.1532, 0.3000]
    - [0.5914, -0.1414, 0.3000]
    - [0.6032, -0.1286, 0.3000]
    - [0.6138, -0.1147, 0.3000]
    - [0.6232, -0.1000, 0.3000]
    - [0.6313, -0.0845, 0.3000]
    - [0.6379, -0.0684, 0.3000]
    - [0.6432, -0.0518, 0.3000]
    - [0.6470, -0.0347, 0.3000]
    - [0.6492, -0.0174, 0.3000]
    - [0.6500, -0.0000, 0.3000]
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 20
dt_s: 0.001
delay_s: 0.0
