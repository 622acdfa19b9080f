"""Command sources, one per mode: the predictive-force rule and the baselines."""

from predforce.control.modes.base import CommandGenerator, CommandTarget, Measurement
from predforce.control.modes.force_accommodation import ForceAccommodationGenerator
from predforce.control.modes.model_based import ModelBasedGenerator, NominalProjector
from predforce.control.modes.predictive import PredictiveForceGenerator

MODE_NAMES = ("auto", "model-based", "force-accommodation")

__all__ = [
    "MODE_NAMES",
    "CommandGenerator",
    "CommandTarget",
    "ForceAccommodationGenerator",
    "Measurement",
    "ModelBasedGenerator",
    "NominalProjector",
    "PredictiveForceGenerator",
]
