"""Simulator of a planar two-link arm whose second link is a flexible
Euler-Bernoulli beam (Choi, Lee and Thompson 1998). SI units throughout.

The classes and functions are those of the extension module ``flexarm._flexarm``
(Rust, pyo3), re-exported here; their documentation is on each of them, and the
type stub is ``__init__.pyi`` beside this file.
"""

from ._flexarm import (
    LogError,
    Model,
    Scenario,
    ScenarioError,
    Sensors,
    SimulationError,
    Simulator,
    __version__,
    read_log,
)

# Sweeps (docs/sweeps.md).
from .sweeps import Params, SweepResult, grid, metric_names, normal, read_sweep, sample, sweep, uniform

# Parameter identification (docs/identify.md); scipy is imported when it runs.
from .identification import IdentifyResult, identify

# The stepping engine of flexarm.gym (not part of the public API).
from ._flexarm import _PressTrackBatch

__all__ = [
    "LogError",
    "Model",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SimulationError",
    "Simulator",
    "__version__",
    "read_log",
    # Sweeps.
    "Params",
    "SweepResult",
    "grid",
    "metric_names",
    "normal",
    "read_sweep",
    "sample",
    "sweep",
    "uniform",
    # Identification.
    "IdentifyResult",
    "identify",
]
