"""flexrobot: tool position estimation for flexible-joint industrial robots.

A Rust core (robot models, discretisations, simulator, estimators, tuning) with a thin
Python layer. Every array function of the models takes one sample (1-D arrays) or a
batch (2-D arrays, one row per sample) and crosses into Rust once per call;
simulations, filter runs and tunings loop in Rust with the GIL released.

Sizes and units, as in the docstrings: ``n_joints`` joints; the state
x = (qa, qm, qa_dot, qm_dot) of arm and motor angles (rad, motor angles on the arm side
of the gearbox) and their rates (rad/s), length ``4 * n_joints``; the input u, motor
torques on the arm side (Nm), length ``n_joints``; torque disturbances w = (va, vm)
(Nm), length ``2 * n_joints``; the measurement z = (qm, a_s), encoder angles (rad) and
``n_acc`` accelerometer axes (m/s²); the tool position, ``n_task`` coordinates (m); a
data set has ``n_samples`` rows at sample time ``ts`` (s).

- Models: :class:`Robot`, :class:`DiscreteModel`, :func:`inverse_kinematics_xz`,
  :func:`discretisation_study`.
- Data: :class:`DataSet`, :class:`Trajectory`, :class:`SpatialTrajectory`,
  :class:`Scenario`, :func:`simulate`,
  :func:`scenario`, :func:`tool_deflection`.
- Estimation: :class:`Filter` returning :class:`Estimate`, :class:`Smoothed` and
  :class:`CramerRaoBound`; :func:`default_noise`, :func:`initial_state`,
  :func:`chi2_interval`.
- Tuning: :func:`tune` (:class:`TuneResult`), :func:`als` (:class:`AlsResult`), for
  the robot of the data's sizes (:func:`flexrobot.tuning.robot_of`).
- Identification: :func:`identify` (:class:`IdentifyResult`), the robot's physical
  parameters from its own logs; :func:`excitation_information` and
  :func:`plan_excitation` (:class:`ExcitationInfo`) to plan the experiment, with
  random moves or :func:`multisine_excitation` (:class:`Excitation`) within joint and
  torque limits.
- Studies: :func:`study` (:class:`StudySpec`, :func:`load_study`) runs a sensitivity or
  robustness study on Dask into a resumable Parquet data set; :func:`analyse_study`
  writes its report (Sobol indices, error-vs-magnitude curves, maps, histograms).
- Errors: :class:`FlexrobotError` and its subclasses (:mod:`flexrobot.errors`).
- Also :mod:`flexrobot.plots`, :mod:`flexrobot.studies`, :mod:`flexrobot.reproduce`
  (with its six-axis section, :mod:`flexrobot.reproduce_six`) and the ``flexrobot``
  command (:mod:`flexrobot.cli`).

Examples
--------
>>> import flexrobot
>>> robot = flexrobot.Robot.nominal()
>>> x, u = robot.static_equilibrium([0.3, -0.2])   # at rest: x (8,), holding torque u (2,)
>>> float(abs(robot.dynamics(x, u)).max()) < 1e-9
True
"""

import importlib as _importlib
from types import ModuleType as _ModuleType

from . import errors
from ._core import (
    DiscreteModel,
    Excitation,
    Robot,
    Scenario,
    SpatialTrajectory,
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
    DTypeError,
    FlexrobotError,
    NonFiniteError,
    NotIdentifiableError,
    NumericalError,
    StudyError,
    ParameterError,
    ShapeError,
)
from .estimation import CramerRaoBound, Estimate, Filter, Smoothed, default_noise, initial_state
from .identification import ExcitationInfo, IdentifyResult, excitation_information, identify, multisine_excitation, plan_excitation
from .simulation import scenario, simulate, tool_deflection
from .tuning import AlsResult, TuneResult, als, tune
from . import study_engine
from .study_engine import StudySpec, load_study, study
from .study_engine import analyse as analyse_study

__all__ = [
    "Robot",
    "DiscreteModel",
    "SpatialTrajectory",
    "Excitation",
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
    "identify",
    "IdentifyResult",
    "excitation_information",
    "plan_excitation",
    "multisine_excitation",
    "ExcitationInfo",
    "study",
    "StudySpec",
    "load_study",
    "analyse_study",
    "study_engine",
    "scenario",
    "tool_deflection",
    "default_noise",
    "initial_state",
    "discretisation_study",
    "chi2_interval",
    "inverse_kinematics_xz",
    "errors",
    "__version__",
]
# and every exception, as flexrobot.errors lists them
__all__ += errors.__all__

# submodules that the package does not import itself (the figures, the reports, the
# command line, the studies' tables): loaded on first use, so that ``flexrobot.plots``
# works after a plain ``import flexrobot``
_LAZY_SUBMODULES = ("cli", "plots", "reproduce", "reproduce_identification", "reproduce_six", "studies")


def __getattr__(name: str) -> _ModuleType:
    if name in _LAZY_SUBMODULES:
        return _importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'flexrobot' has no attribute {name!r}")
