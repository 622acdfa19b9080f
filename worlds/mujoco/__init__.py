"""The MuJoCo world: the same controller on a dynamic arm, with a simulated wrist sensor.

Importing this package does not import :mod:`mujoco` (an optional extra,
``pip install 'predforce[mujoco]'``); :mod:`predforce.worlds.mujoco.world` does.
"""
