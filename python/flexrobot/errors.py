"""The exceptions flexrobot raises.

Every error is a :class:`FlexrobotError`; errors caused by bad input are also
:class:`ValueError`, so ``except ValueError`` catches them as a NumPy user expects, and
numerical failures are :class:`ArithmeticError`. Each error of the Rust core arrives
as the fitting class here, with a message that names what was wrong.

Examples
--------
>>> import numpy as np
>>> import flexrobot
>>> robot = flexrobot.Robot.nominal()
>>> try:
...     robot.dynamics(np.zeros(7), np.zeros(2))
... except flexrobot.ShapeError as e:
...     print(e)
x has shape (7,), expected (8,) or (M, 8)
>>> issubclass(flexrobot.ShapeError, ValueError)
True
"""

from __future__ import annotations

__all__ = [
    "FlexrobotError",
    "ShapeError",
    "DTypeError",
    "NonFiniteError",
    "ParameterError",
    "DescriptionError",
    "NumericalError",
    "DivergenceError",
    "DataError",
    "NotIdentifiableError",
    "StudyError",
]


class FlexrobotError(Exception):
    """Base class of every flexrobot error.

    Raised as itself for misuse that is neither bad input nor a numerical failure,
    e.g. :meth:`Filter.step <flexrobot.Filter.step>` before
    :meth:`~flexrobot.Filter.reset`.
    """


class ShapeError(FlexrobotError, ValueError):
    """An array has the wrong shape: the message names it and the shape expected.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> flexrobot.Robot.nominal().tool_position(np.zeros(3))
    Traceback (most recent call last):
    ...
    flexrobot.errors.ShapeError: qa has shape (3,), expected (2,) or (M, 2)
    """


class DTypeError(FlexrobotError, TypeError, ValueError):
    """An array's values are not real numbers: strings, complex values, other objects.

    What NumPy turns into float64 without losing a value is accepted: bool, integer and
    float arrays of any width, lists and object arrays of numbers. The message names the
    array. It is also a ``TypeError`` and a ``ValueError``, as NumPy raises one or the
    other for such values.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> flexrobot.Robot.nominal().tool_position(np.array([0.1j, 0.2]))
    Traceback (most recent call last):
    ...
    flexrobot.errors.DTypeError: qa has complex values; expected real numbers (float64, or anything NumPy converts to it without loss)
    """


class NonFiniteError(FlexrobotError, ValueError):
    """An input or a result is NaN or infinite: the message names it and where."""


class ParameterError(FlexrobotError, ValueError):
    """A physical parameter or a setting is out of range or unknown.

    Examples
    --------
    >>> import flexrobot
    >>> flexrobot.DiscreteModel(flexrobot.Robot.nominal(), "midpoint")
    Traceback (most recent call last):
    ...
    flexrobot.errors.ParameterError: invalid setting scheme: unknown scheme "midpoint"; expected "euler" or "rk4"
    """


class DescriptionError(FlexrobotError, ValueError):
    """A robot description (URDF, flexibility file) cannot be read or used."""


class NumericalError(FlexrobotError, ArithmeticError):
    """A numerical failure, e.g. a mass matrix that is not positive definite."""


class DivergenceError(FlexrobotError, ArithmeticError):
    """A filter diverged: the message names the sample and what failed there."""


class DataError(FlexrobotError, ValueError):
    """A data set is unusable: a malformed file, missing or inconsistent columns.

    Also raised when an analysis needs a truth the data set lacks (``p_true`` for tool
    errors and tuning, ``x_true`` for the Cramér–Rao bound and the tool deflection).
    """


class NotIdentifiableError(FlexrobotError, ValueError):
    """The data do not determine the quantity asked for (e.g. ALS's rank test failed)."""


class StudyError(FlexrobotError, ValueError):
    """A study cannot start: the message names what is unusable.

    Its spec, a design point's robot or path, its results directory or its scheduler:
    nothing has run then and nothing has been written.

    Examples
    --------
    >>> import flexrobot
    >>> from flexrobot.study_engine import Design, Factor, StudySpec
    >>> StudySpec("s", (Factor("k1", "parameter", "k1", (-1.5, 0.2)),), (Design("oat"),))
    Traceback (most recent call last):
    ...
    flexrobot.errors.StudyError: factor 'k1': a relative error of -1.5 makes the parameter zero or negative (truth = nominal · (1 + x) needs x > -1)
    """
