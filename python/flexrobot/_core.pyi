"""Type stubs of the native core ``flexrobot._core``.

Sizes: N joints; state x = (qa, qm, qa_dot, qm_dot) of length 4N; input u of length
N (motor torques, arm side); torque disturbance w = (va, vm) of length 2N;
measurement z = (qm, a_s, ω_s) of length N + n_a + n_g (n_a accelerometer and n_g gyro
axes; n_g = 0 without a gyro, as on the two-axis robot); tool position
of length n_task. Every array function takes one sample (1-D arrays) or a batch
(2-D arrays, M rows); outputs gain a leading M axis for batches. Inputs are anything
NumPy converts to float64 without losing a value (strings, complex values and other
objects are a DTypeError naming the argument); counts and seeds are Python integers
(one out of range is a ParameterError naming it).
"""

from __future__ import annotations

from os import PathLike
from typing import Any, Sequence, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

F64 = NDArray[np.float64]

class ModeDict(TypedDict):
    frequency_hz: float
    damping_ratio: float
    re: float
    im: float

class StudyRow(TypedDict):
    scheme: str
    substeps: int
    ts: float
    evaluations: int
    tool_error: float
    state_error: float
    spectral_radius: float
    stable: bool

class Robot:
    """A flexible-joint robot (immutable)."""

    @staticmethod
    def nominal() -> Robot:
        """The nominal two-axis robot of MODEL.md (closed form)."""
    @staticmethod
    def two_axis(
        arm: dict[str, float] | None = None,
        joints: Sequence[dict[str, Any]] | None = None,
        accelerometer: dict[str, Any] | None = None,
        encoder_noise_std: float | None = None,
    ) -> Robot:
        """The two-axis robot with parameters overridden (missing keys keep nominal values).

        arm keys: l1 l2 m1 m2 c1 c2 i1 i2 g; joint keys: gear_ratio motor_inertia k1 k3
        damping viscous_friction coulomb_friction coulomb_smoothing; accelerometer keys:
        rotation (3×3, sensor axes in tool frame) offset (3,) bias (3,) axes noise_std.
        """
    @staticmethod
    def from_urdf(urdf_path: str | PathLike[str], flex_path: str | PathLike[str]) -> Robot:
        """A robot from a URDF file and its joint flexibility file (TOML)."""
    @staticmethod
    def from_urdf_string(urdf: str, flex: str) -> Robot: ...
    @staticmethod
    def two_axis_from_urdf() -> Robot:
        """The two-axis robot from its shipped URDF (a serial chain, RNEA)."""
    @staticmethod
    def two_axis_description() -> tuple[str, str]:
        """The shipped URDF and flexibility TOML text of the two-axis robot."""
    @staticmethod
    def six_axis() -> Robot:
        """The six-axis robot of MODEL6.md (KR 210 class, 60 kg spindle, accelerometer + gyro)."""
    @staticmethod
    def six_axis_description() -> tuple[str, str]:
        """The shipped URDF and flexibility TOML text of the six-axis robot."""
    def with_joints(self, joints: Sequence[dict[str, Any]]) -> Robot: ...
    def with_accelerometer(self, accelerometer: dict[str, Any]) -> Robot: ...
    def with_gyro(self, gyro: dict[str, Any] | None) -> Robot:
        """The robot with a gyro (rotation, bias, axes, noise_std over the present or nominal one), or none."""
    @property
    def n_joints(self) -> int: ...
    @property
    def n_state(self) -> int: ...
    @property
    def n_input(self) -> int: ...
    @property
    def n_disturbance(self) -> int: ...
    @property
    def n_measurement(self) -> int:
        """Measurement length N + n_a + n_g: encoders, accelerometer axes, gyro axes."""
    @property
    def n_task(self) -> int: ...
    @property
    def kind(self) -> str:
        """"two_axis" (closed form) or "chain" (URDF)."""
    def params(self) -> dict[str, Any]: ...
    def dynamics(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> F64:
        """x_dot = f(x, u, w), (…, 4N): the paper's (3.2) with the torques of (4.1)."""
    def dynamics_jacobians(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> tuple[F64, F64, F64]:
        """(x_dot (…, 4N), ∂f/∂x (…, 4N, 4N), ∂f/∂w (…, 4N, 2N)); ∂f/∂u = ∂f/∂w[..., N:]."""
    def measurement(self, x: ArrayLike, u: ArrayLike) -> F64:
        """z = h(x, u) = (qm, a_s, ω_s) without noise, (…, N + n_a + n_g): (3.6)–(3.7), MODEL6.md."""
    def measurement_jacobian(self, x: ArrayLike, u: ArrayLike) -> tuple[F64, F64]:
        """(z (…, N + n_a + n_g), H = ∂h/∂x (…, N + n_a + n_g, 4N))."""
    def tool_position(self, qa: ArrayLike) -> F64:
        """p(qa), (…, n_task)."""
    def tool_jacobian(self, qa: ArrayLike) -> F64:
        """J = ∂p/∂qa, (…, n_task, N)."""
    def tool_pose(self, qa: ArrayLike) -> tuple[F64, F64]:
        """(R_wt (…, 3, 3), p (…, 3)): the tool frame's world pose."""
    def pose_error(self, qa_hat: ArrayLike, qa: ArrayLike) -> F64:
        """(…, 2): tool position error (m) and orientation error ∠(R̂ᵀR) (rad) of qa_hat against qa."""
    def tool_pose_jacobian(self, qa: ArrayLike) -> F64:
        """The full tool Jacobian (…, 6, N), world frame: ∂p/∂qa, then J_ω."""
    def tool_pose_covariance(self, qa: ArrayLike, p: ArrayLike) -> F64:
        """(…, 6, 6): J P_qa Jᵀ, the tool pose covariance (position m², rotation rad²) from state covariances p (…, k, k)."""
    def tool_acceleration_bias(self, qa: ArrayLike, qa_dot: ArrayLike) -> F64:
        """J̇ q̇, (…, n_task)."""
    def mass_matrix(self, qa: ArrayLike) -> F64:
        """Ma(qa), (…, N, N)."""
    def coriolis_matrix(self, qa: ArrayLike, qa_dot: ArrayLike) -> F64:
        """C(qa, qa_dot), (…, N, N), Christoffel form (Ṁ − 2C skew)."""
    def gravity_torque(self, qa: ArrayLike) -> F64:
        """G(qa), (…, N)."""
    def inverse_dynamics(self, qa: ArrayLike, qa_dot: ArrayLike, qa_ddot: ArrayLike) -> F64:
        """Ma q̈ + C q̇ + G, (…, N)."""
    def energy(self, x: ArrayLike) -> F64:
        """Kinetic + gravity + spring energy (J), (…,)."""
    def static_equilibrium(self, qa: ArrayLike) -> tuple[F64, F64]:
        """(x at rest (…, 4N), holding torque u = G(qa) (…, N))."""
    def modes(self, qa: ArrayLike) -> list[ModeDict]:
        """Oscillatory modes of the linearisation at the static pose qa, by frequency."""

class DiscreteModel:
    """x_{k+1} = F(x_k, u_k, w_k): `substeps` steps of `scheme` per sample `ts`."""

    def __init__(self, robot: Robot, scheme: str = "rk4", ts: float = 5e-4, substeps: int = 1) -> None: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def scheme(self) -> str: ...
    @property
    def ts(self) -> float: ...
    @property
    def substeps(self) -> int: ...
    def step(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> F64:
        """x_{k+1}, (…, 4N)."""
    def step_jacobians(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> tuple[F64, F64, F64]:
        """(x_{k+1}, A = ∂F/∂x (…, 4N, 4N), B = ∂F/∂w (…, 4N, 2N)), exact through the stages."""
    def process_noise(self, x: ArrayLike, u: ArrayLike, qv: ArrayLike) -> F64:
        """Q = B(x) Qv B(x)ᵀ (…, 4N, 4N) for Qv (2N, 2N): the paper's (4.2)."""

def discretisation_study(
    robot: Robot, ts: float | Sequence[float], variants: Sequence[Sequence[str | int]] | None = None, seed: int = 0
) -> list[StudyRow]:
    """One-sample error against a fine RK4 reference and stability per (Ts, scheme, n)."""

def inverse_kinematics_xz(robot: Robot, p: ArrayLike) -> F64:
    """Arm angles (…, N) reaching the tool positions p (2,) or (M, 2) (x, z)."""

class SpatialTrajectory:
    """A sampled 3-D tool reference with the tool orientation held (six-axis robots)."""

    @staticmethod
    def model6_path(ts: float = 5e-4) -> SpatialTrajectory:
        """MODEL6.md's tilted rectangle and circle, tool z down."""
    @staticmethod
    def polyline(points: ArrayLike, orientation: ArrayLike | None = None,
                 v_max: float = 1.0, a_max: float = 10.0, j_max: float = 500.0, rest: float = 0.2,
                 ts: float = 5e-4) -> SpatialTrajectory:
        """Rest-to-rest moves through `points` (k, 3), any array-like; raises if not (k, 3) and finite."""
    @staticmethod
    def circle(center: Sequence[float], radius: float, turns: float = 1.0, tilt: float = 0.0,
               orientation: ArrayLike | None = None, v_max: float = 1.0, a_max: float = 10.0,
               j_max: float = 500.0, rest: float = 0.2, ts: float = 5e-4) -> SpatialTrajectory: ...
    @property
    def ts(self) -> float: ...
    @property
    def t(self) -> F64:
        """(M,)"""
    @property
    def position(self) -> F64:
        """(M, 3)"""
    @property
    def velocity(self) -> F64:
        """(M, 3)"""
    @property
    def acceleration(self) -> F64:
        """(M, 3)"""
    @property
    def orientation(self) -> F64:
        """(3, 3): the held R_wt."""
    @property
    def description(self) -> str: ...
    @property
    def duration(self) -> float: ...
    def __len__(self) -> int: ...
    def sigma_min(self, robot: Robot) -> float:
        """Smallest 6 × 6 tool-Jacobian singular value along the path (raises if unreachable or singular)."""

class Trajectory:
    """A sampled tool reference in the (x, z) plane, jerk-limited rest-to-rest moves."""

    @staticmethod
    def reference_path(ts: float = 5e-4) -> Trajectory: ...
    @staticmethod
    def polyline(waypoints: ArrayLike, v_max: float = 1.0, a_max: float = 10.0,
                 j_max: float = 500.0, rest: float = 0.2, ts: float = 5e-4) -> Trajectory:
        """Rest-to-rest moves through `waypoints` (k, 2) of (x, z), any array-like."""
    @staticmethod
    def circle(center: Sequence[float], radius: float, turns: float = 1.0, v_max: float = 1.0,
               a_max: float = 10.0, j_max: float = 500.0, rest: float = 0.2, ts: float = 5e-4) -> Trajectory: ...
    @staticmethod
    def figure_eight(center: Sequence[float], half_width: float, height: float, v_max: float = 1.0,
                     a_max: float = 10.0, j_max: float = 500.0, rest: float = 0.2, ts: float = 5e-4) -> Trajectory: ...
    @staticmethod
    def random_moves(robot: Robot, lo: Sequence[float], hi: Sequence[float], n_moves: int, seed: int = 0,
                     v_max: float = 1.0, a_max: float = 10.0, j_max: float = 500.0, rest: float = 0.2,
                     ts: float = 5e-4) -> Trajectory: ...
    @property
    def ts(self) -> float: ...
    @property
    def t(self) -> F64:
        """(M,)"""
    @property
    def position(self) -> F64:
        """(M, 2)"""
    @property
    def velocity(self) -> F64:
        """(M, 2)"""
    @property
    def acceleration(self) -> F64:
        """(M, 2)"""
    @property
    def jerk(self) -> F64:
        """(M, 2)"""
    @property
    def waypoints(self) -> list[tuple[float, float]]: ...
    @property
    def waypoint_times(self) -> list[float]: ...
    @property
    def description(self) -> str: ...
    @property
    def duration(self) -> float: ...
    def __len__(self) -> int: ...
    def check_reachable(self, robot: Robot) -> None: ...

class Excitation:
    """A multisine joint reference within joint and torque limits (flexrobot.multisine_excitation)."""

    @staticmethod
    def multisine(robot: Robot, amplitude: list[float], center: list[float] | None = None, base_frequency: float = 0.2,
                  harmonics: int = 3, periods: int = 1, ramp: float = 0.5, ts: float = 5e-4, seed: int = 0,
                  position_limits: Sequence[Sequence[float]] | None = None, velocity_limits: list[float] | None = None,
                  torque_limits: list[float] | None = None) -> Excitation: ...
    @property
    def ts(self) -> float: ...
    @property
    def t(self) -> F64: ...
    @property
    def q(self) -> F64: ...
    @property
    def qd(self) -> F64: ...
    @property
    def qdd(self) -> F64: ...
    @property
    def position(self) -> F64: ...
    @property
    def scale(self) -> float: ...
    @property
    def peak_velocity(self) -> list[float]: ...
    @property
    def peak_torque(self) -> list[float]: ...
    @property
    def description(self) -> str: ...
    def __len__(self) -> int: ...

class Scenario:
    """Nominal (filter) robot, true robot with sensor errors, noise levels, controller."""

    @staticmethod
    def sim1() -> Scenario: ...
    @staticmethod
    def sim2() -> Scenario: ...
    @staticmethod
    def sim3() -> Scenario: ...
    @staticmethod
    def by_name(name: str) -> Scenario: ...
    @staticmethod
    def custom(name: str, nominal: Robot, truth: Robot, noise: dict[str, float | list[float]] | None = None,
               controller: dict[str, Any] | None = None, ts: float = 5e-4, substeps: int = 10,
               differences: str = "") -> Scenario: ...
    def noise_free(self) -> Scenario: ...
    def with_change(self, at: float, truth: Robot) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def differences(self) -> str: ...
    @property
    def nominal(self) -> Robot: ...
    @property
    def truth(self) -> Robot: ...
    @property
    def noise(self) -> dict[str, float | list[float]]: ...
    @property
    def ts(self) -> float: ...
    @property
    def substeps(self) -> int: ...

def simulate_raw(scenario: Scenario, trajectory: Trajectory | SpatialTrajectory | Excitation | None = None,
                 seed: int = 0) -> dict[str, Any]:
    """t (M,), u (M, N), z (M, N + n_a + n_g), x_true (M, 4N), p_true, a_true (M, n_a + n_g), p_ref, w, ts, description."""

class Filter:
    """The native estimator behind flexrobot.Filter (see estimation.py)."""

    def __init__(self, robot: Robot, kind: str, scheme: str, ts: float, substeps: int, noise: str,
                 q: ArrayLike, r: ArrayLike, joseph: bool = True, bias_walk: float | None = None,
                 gyro_bias_walk: float | None = None, alpha: float = 1.0, beta: float = 2.0,
                 kappa: float = 0.0, estimate: list[str] | None = None, parameter_walk: float = 0.05,
                 parameter_prior: float = 0.2, divergence_nis: float | None = 1e4, divergence_samples: int = 100,
                 on_divergence: str = "raise", inflation: float = 100.0) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def noise(self) -> str: ...
    @property
    def bias(self) -> bool: ...
    @property
    def parameters(self) -> list[str]: ...
    def default_prior(self, z: ArrayLike) -> tuple[F64, F64]: ...
    def default_prior_covariance(self) -> F64: ...
    def checked_prior(self, x0: ArrayLike, p0: ArrayLike) -> tuple[F64, F64]:
        """(x0, P0) checked as run and reset check them (finite, P0 a covariance, physical)."""
    @property
    def n_state(self) -> int: ...
    def run(self, u: ArrayLike, z: ArrayLike, x0: ArrayLike, p0: ArrayLike, truth: ArrayLike | None = None,
            store_covariance: bool = False, parallel: bool = True, divergence_nis: float | None = None,
            divergence_samples: int = 100) -> dict[str, F64]: ...
    def smooth(self, u: ArrayLike, z: ArrayLike, x0: ArrayLike, p0: ArrayLike) -> dict[str, F64]: ...
    def crb(self, x_true: ArrayLike, u: ArrayLike, p0: ArrayLike) -> dict[str, F64]: ...
    def reset(self, x0: ArrayLike, p0: ArrayLike) -> None: ...
    def step(self, z: ArrayLike, u: ArrayLike) -> tuple[F64, float]: ...
    def step_batch(self, z: ArrayLike, u: ArrayLike) -> tuple[F64, F64]: ...
    @property
    def recoveries(self) -> list[int]: ...
    def soak(self, steps: int, window: int = 1000, seed: int = 1) -> dict[str, Any]: ...

def chi2_interval(dof: float, samples: int, prob: float = 0.95) -> tuple[float, float]:
    """Acceptance interval of the average of `samples` χ²(dof) variables."""

def default_noise(robot: Robot, ts: float = 5e-4) -> tuple[F64, F64, F64]:
    """MODEL.md's untuned (Qv (2N, 2N), Q (4N, 4N), R (nz, nz)) at the sample time ts."""
def initial_state(robot: Robot, z0: ArrayLike) -> F64:
    """The equilibrium (4N,) at rest whose motor angles are z0[:N]."""

def information_raw(robot: Robot, logs: list[dict[str, ArrayLike]], params: list[str], ts: float = 5e-4) -> dict[str, Any]:
    """The Fisher information of logs about parameters at the robot; see flexrobot.excitation_information."""
def identify_raw(robot: Robot, logs: list[dict[str, ArrayLike]], params: list[str], ts: float = 5e-4,
                 bound_factor: float = 2.0, budget: int = 400, n_samples: int = 0, n_starts: int = 1, seed: int = 0,
                 progress: Any = None, noise: list[str] = ..., substeps: int = 1,
                 check_discretisation: bool = True, score_lag: int | None = None) -> dict[str, Any]:
    """Identify physical parameters from logs, each a dict with u (M, N), z (M, nz); see flexrobot.identify."""
def parameter_values(robot: Robot, params: list[str]) -> tuple[list[str], list[float]]:
    """The values of the physical parameters `params` in `robot`, one name per parameter."""
def with_parameter_values(robot: Robot, params: list[str], values: list[float]) -> Robot:
    """`robot` with the physical parameters `params` (expanded as parameter_values names them) set to `values`."""
def updated_flexibility_toml(flex: str, robot: Robot) -> str:
    """The flexibility file `flex` with the robot's joints and sensors written into it."""
def tune_raw(robot: Robot, datasets: list[dict[str, Any]], scheme: str = "euler", parameterisation: str = "lambda",
             metric: str = "norm2", ts: float = 5e-4, budget: int = 600, n_samples: int = 24, n_starts: int = 3,
             seed: int = 0, progress: Any = None, q_tilde: ArrayLike | None = None,
             r_tilde: ArrayLike | None = None) -> dict[str, Any]:
    """Tune on data sets, each a dict with u (M, N), z (M, nz), p_true (M, n_task), from
    the guess (q_tilde: Q̃v (2N, 2N) for "torque", else Q̃ (4N, 4N); r_tilde (nz, nz)) at
    θ = 1, the robot's default noise where None."""
def tune_scenario(name: str, seed: int, samples: int | None = None, scheme: str = "euler",
                  parameterisation: str = "lambda", metric: str = "norm2", budget: int = 600, n_samples: int = 24,
                  n_starts: int = 3, opt_seed: int = 0, progress: Any = None) -> dict[str, Any]:
    """Tune on a named scenario with the problem built in Rust (the Rust tests' path)."""
def als_raw(a: ArrayLike, c: ArrayLike, g: ArrayLike, l: ArrayLike, e: ArrayLike, lags: int = 15,
            burn_in: int = 100, trace_penalty: float = 0.0, psd: bool = False) -> dict[str, Any]:
    """ALS from innovations: diagonal (QP) or, psd=True, full Q_w ⪰ 0, R ⪰ 0."""
def als_time_varying_raw(robot: Robot, scheme: str, ts: float, u: ArrayLike, z: ArrayLike, lags: int = 15,
                         burn_in: int = 200, guess: float = 10.0, trace_penalty: float = 0.0) -> dict[str, Any]:
    """The time-varying ALS on a robot log: qv, r, residual, singular_values, samples."""
def box_qp(p: ArrayLike, q: Sequence[float], lo: Sequence[float], hi: Sequence[float]) -> list[float]:
    """min ½ xᵀPx + qᵀx on lo ≤ x ≤ hi (Clarabel)."""
def steady_state_gain(a: ArrayLike, c: ArrayLike, q: ArrayLike, r: ArrayLike) -> F64: ...
