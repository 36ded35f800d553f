"""The exceptions flexrobot raises.

Every error is a :class:`FlexrobotError`; errors caused by bad input are also
:class:`ValueError`, so ``except ValueError`` catches them as a NumPy user expects.
"""

from __future__ import annotations

__all__ = [
    "FlexrobotError",
    "ShapeError",
    "NonFiniteError",
    "ParameterError",
    "DescriptionError",
    "NumericalError",
    "DivergenceError",
    "DataError",
    "NotIdentifiableError",
]


class FlexrobotError(Exception):
    """Base class of every flexrobot error."""


class ShapeError(FlexrobotError, ValueError):
    """An array has the wrong shape: the message names it and the shape expected."""


class NonFiniteError(FlexrobotError, ValueError):
    """An input or a result is NaN or infinite: the message names it and where."""


class ParameterError(FlexrobotError, ValueError):
    """A physical parameter or a setting is out of range or unknown."""


class DescriptionError(FlexrobotError, ValueError):
    """A robot description (URDF, flexibility file) cannot be read or used."""


class NumericalError(FlexrobotError, ArithmeticError):
    """A numerical failure, e.g. a mass matrix that is not positive definite."""


class DivergenceError(FlexrobotError, ArithmeticError):
    """A filter diverged: the message names the sample and what failed there."""


class DataError(FlexrobotError, ValueError):
    """A data set file is malformed: missing columns, lengths that disagree."""


class NotIdentifiableError(FlexrobotError, ValueError):
    """The data do not determine the quantity asked for (e.g. ALS's rank test failed)."""
