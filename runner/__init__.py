"""predforce: predictive-force control for constrained-trajectory work."""

__version__ = "0.1.0"
