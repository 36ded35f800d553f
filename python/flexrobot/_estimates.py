"""What the estimators of :mod:`flexrobot.estimation` return: the filtered estimate, the
smoothed one and the posterior Cramér–Rao bound, one row per sample.

They are frozen dataclasses built from the arrays the Rust core hands back, and are
re-exported as ``flexrobot.estimation.X`` and ``flexrobot.X``. Sizes as there:
``n_samples`` samples, ``n_joints`` joints, ``n_acc`` IMU rows, ``n_task`` tool
coordinates, ``n_state`` the filter's state length (``4 * n_joints``, then any
parameter and bias states).
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from .data import DataSet
from .errors import DataError, ShapeError

__all__ = ["Estimate", "Smoothed", "CramerRaoBound"]


class _ToolEstimate:
    """An estimate of the tool position per sample (``tool``, shape (n_samples, n_task))."""

    tool: NDArray[np.float64]

    def tool_error(self, data: DataSet) -> NDArray[np.float64]:
        """Tool position error ‖p_true − p(q̂a)‖ per sample: the paper's figure of merit.

        Parameters
        ----------
        data : DataSet
            The data set that was filtered or smoothed; it must have ``p_true``.

        Returns
        -------
        ndarray, shape (n_samples,)
            The Euclidean tool error (m).

        Raises
        ------
        DataError
            If `data` has no true tool position.
        ShapeError
            If `data` is not the data set of this estimate (another length or robot).
        """
        if data.p_true is None:
            raise DataError("the data set has no true tool position")
        if data.p_true.shape != self.tool.shape:
            raise ShapeError(f"the data set's p_true has shape {data.p_true.shape} but the estimate's tool {self.tool.shape}")
        return np.linalg.norm(data.p_true - self.tool, axis=1)


@dataclasses.dataclass(frozen=True)
class Estimate(_ToolEstimate):
    """What a filter run returns: the filtered estimate x̂_{k|k}, one row per sample.

    Attributes
    ----------
    x : ndarray, shape (n_samples, n_state)
        x̂_{k|k}: (qa, qm, qa_dot, qm_dot) in rad and rad/s, then any estimated
        parameters (ln θ) and bias states (accelerometer axes in m/s², then gyro axes in
        rad/s).
    p_diag : ndarray, shape (n_samples, n_state)
        The diagonal of P_{k|k}.
    tool : ndarray, shape (n_samples, n_task)
        Estimated tool position p(q̂a) (m).
    tool_cov : ndarray, shape (n_samples, n_task, n_task)
        Its covariance J P_{k|k} Jᵀ (m²), J = ∂p/∂qa.
    innovation : ndarray, shape (n_samples, n_joints + n_acc)
        Innovations z_k − h(x̂_{k|k−1}, u_k) (rad, m/s², rad/s); NaN where not measured.
    nis : ndarray, shape (n_samples,)
        Normalised innovation squared, χ²(n_active) for a consistent filter.
    n_active : ndarray, shape (n_samples,)
        Measurement rows used per sample (the NIS's degrees of freedom), as float64.
    log_likelihood : ndarray, shape (n_samples,)
        log p(z_k | z_{1:k−1}) per sample.
    nees : ndarray, shape (n_samples,), optional
        Normalised estimation error squared against the data set's true state; None
        without one, or with bias states (the truth has no bias entries).
    p : ndarray, shape (n_samples, n_state, n_state), optional
        P_{k|k}, when the run was asked to store it.
    """

    x: NDArray[np.float64]
    p_diag: NDArray[np.float64]
    tool: NDArray[np.float64]
    tool_cov: NDArray[np.float64]
    innovation: NDArray[np.float64]
    nis: NDArray[np.float64]
    n_active: NDArray[np.float64]
    log_likelihood: NDArray[np.float64]
    nees: Optional[NDArray[np.float64]] = None
    p: Optional[NDArray[np.float64]] = None

    def bias(self, n_joints: int, n_parameters: int = 0) -> Optional[NDArray[np.float64]]:
        """The estimated IMU bias (accelerometer, then gyro rows) per sample, if the filter had bias states.

        Parameters
        ----------
        n_joints : int
            Number of joints of the filter's robot; the bias states follow the first
            ``4 * n_joints`` (and the estimated parameters).
        n_parameters : int, default 0
            Number of parameters the filter estimated online (``len(Filter.parameters)``),
            whose states come before the biases.

        Returns
        -------
        ndarray, shape (n_samples, n_acc), or None
            The bias estimate (accelerometer axes in m/s², then gyro axes in rad/s), or
            None without bias states.
        """
        start = 4 * n_joints + n_parameters
        return self.x[:, start:] if self.x.shape[1] > start else None


@dataclasses.dataclass(frozen=True)
class Smoothed(_ToolEstimate):
    """What the RTS smoother returns: the smoothed estimate x̂_{k|M}, one row per sample.

    Each estimate uses the whole log, past and future samples, so it is for offline
    analysis (M is the number of samples).

    Attributes
    ----------
    x : ndarray, shape (n_samples, n_state)
        x̂_{k|M}, its states in the order and units of :attr:`Estimate.x`.
    p_diag : ndarray, shape (n_samples, n_state)
        The diagonal of the smoothed covariance P_{k|M}.
    tool : ndarray, shape (n_samples, n_task)
        Smoothed tool position p(q̂a) (m).
    """

    x: NDArray[np.float64]
    p_diag: NDArray[np.float64]
    tool: NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class CramerRaoBound:
    """The posterior Cramér–Rao bound per sample: no estimator's error covariance is smaller.

    The Fisher information J_k is propagated along the true states with the filter's
    noise models (the EKF's linearisation); the bound after the update with z_k is
    J_k⁻¹.

    Attributes
    ----------
    p_diag : ndarray, shape (n_samples, n_state)
        The diagonal of J_k⁻¹, in the state's units squared (rad², (rad/s)²).
    tool_cov : ndarray, shape (n_samples, n_task, n_task)
        The bound on the tool position covariance, G J_k⁻¹ Gᵀ with G = ∂p/∂x (m²).
    tool_rms : ndarray, shape (n_samples,)
        √tr(tool_cov): the floor on the RMS tool position error (m).
    orientation_cov : ndarray, shape (n_samples, 3, 3)
        The bound on the covariance of the tool's small rotation θ (world axes, rad²),
        J_ω J_k⁻¹ J_ωᵀ with J_ω the angular rows of the tool Jacobian: to first order
        the orientation error R = exp([θ]×) R̂ has θ = J_ω δqa.
    orientation_rms : ndarray, shape (n_samples,)
        √tr(orientation_cov): the floor on the RMS orientation error ∠(R̂ᵀR) (rad).
    """

    p_diag: NDArray[np.float64]
    tool_cov: NDArray[np.float64]
    tool_rms: NDArray[np.float64]
    orientation_cov: NDArray[np.float64]
    orientation_rms: NDArray[np.float64]
