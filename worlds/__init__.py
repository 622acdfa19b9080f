"""Simulated worlds that close the loop around the controller.

The kinematic truss world (the quasi-static plant on a constraint path, the point sensor
with its faults), the communication link, and the simulated operators. Nothing in
:mod:`predforce.control` imports from here: the controller sees only what a real system
would, and the world's truth is for metrics and checks.
"""
