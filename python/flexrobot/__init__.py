"""flexrobot: tool position estimation for flexible industrial robots.

A Rust core (models, discretisations, estimators) with a thin Python layer. Every
array function takes one sample (1-D arrays) or a batch (2-D arrays, one row per
sample) and crosses into Rust once per call.

>>> import flexrobot
>>> robot = flexrobot.Robot.nominal()
>>> x, u = robot.static_equilibrium([0.3, -0.2])
>>> float(abs(robot.dynamics(x, u)).max()) < 1e-9
True
"""

from __future__ import annotations

from . import errors
from ._core import DiscreteModel, Robot, __version__, discretisation_study
from .errors import (
    DescriptionError,
    FlexrobotError,
    NonFiniteError,
    NumericalError,
    ParameterError,
    ShapeError,
)

__all__ = [
    "Robot",
    "DiscreteModel",
    "discretisation_study",
    "errors",
    "FlexrobotError",
    "ShapeError",
    "NonFiniteError",
    "ParameterError",
    "DescriptionError",
    "NumericalError",
    "__version__",
]
