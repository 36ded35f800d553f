"""flexrobot: tool position estimation for flexible industrial robots.

A Rust core (models, discretisations, simulator, estimators) with a thin Python layer.
Every array function takes one sample (1-D arrays) or a batch (2-D arrays, one row per
sample) and crosses into Rust once per call; simulations and filter runs loop in Rust
with the GIL released.

>>> import flexrobot
>>> robot = flexrobot.Robot.nominal()
>>> x, u = robot.static_equilibrium([0.3, -0.2])
>>> float(abs(robot.dynamics(x, u)).max()) < 1e-9
True
"""

from __future__ import annotations

from . import errors
from ._core import (
    DiscreteModel,
    Robot,
    Scenario,
    Trajectory,
    __version__,
    chi2_interval,
    discretisation_study,
    inverse_kinematics_xz,
)
from .data import DataSet
from .errors import (
    DataError,
    DescriptionError,
    DivergenceError,
    FlexrobotError,
    NonFiniteError,
    NotIdentifiableError,
    NumericalError,
    ParameterError,
    ShapeError,
)
from .estimation import CramerRaoBound, Estimate, Filter, Smoothed, default_noise, initial_state
from .simulation import scenario, simulate, tool_deflection
from .tuning import AlsResult, TuneResult, als, tune

__all__ = [
    "Robot",
    "DiscreteModel",
    "Trajectory",
    "Scenario",
    "DataSet",
    "Filter",
    "Estimate",
    "Smoothed",
    "CramerRaoBound",
    "simulate",
    "tune",
    "als",
    "TuneResult",
    "AlsResult",
    "scenario",
    "tool_deflection",
    "default_noise",
    "initial_state",
    "discretisation_study",
    "chi2_interval",
    "inverse_kinematics_xz",
    "errors",
    "FlexrobotError",
    "ShapeError",
    "NonFiniteError",
    "ParameterError",
    "DescriptionError",
    "NumericalError",
    "DivergenceError",
    "DataError",
    "NotIdentifiableError",
    "__version__",
]
