//! The rigid arm: kinematics and rigid-body dynamics on the arm side of the gears.
//!
//! An [`Arm`] is one of
//! - [`TwoAxisArm`]: the closed-form two-link arm of the paper (axes 2 and 3 of an
//!   industrial robot, moving in the vertical x–z plane), and
//! - [`SerialChain`]: any serial chain of revolute joints, e.g. loaded from URDF,
//!   evaluated with the recursive Newton–Euler algorithm.
//!
//! Both give the same quantities, so the flexible-joint layer ([`crate::Robot`]) and
//! everything above it work for N joints. Vectors of joint quantities have length
//! [`Arm::dof`]; Cartesian quantities are 3-vectors in the world frame (x forward,
//! y the common joint axis of the planar robot, z up) unless said otherwise.
//!
//! All evaluations take a workspace [`ArmData`] made once by [`Arm::new_data`]; none of
//! them allocates.

mod chain;
mod trig;
mod two_axis;
mod world;

pub(crate) use chain::KEPT_PASSES;
pub use chain::{
    ChainData, ChainJoint, ChainLink, SerialChain, INERTIA_LIMIT, LENGTH_LIMIT, MASS_LIMIT,
};
pub use two_axis::{TwoAxisArm, TwoAxisParams};

use two_axis::TwoAxisTrig;

use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};

/// Whether `a` and `b` are the same configuration bit for bit (−0 is not +0: their sines
/// differ in sign), as the caches of what depends on $q$ alone compare it.
#[inline]
pub(crate) fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Partial derivatives of the specific force $f_t(q,\dot q,\ddot q)$ (3 × N each).
pub struct SpecificForceDerivatives<'a> {
    /// $\partial f_t / \partial q$.
    pub dq: &'a mut Matrix3xX<f64>,
    /// $\partial f_t / \partial \dot q$.
    pub dqd: &'a mut Matrix3xX<f64>,
    /// $\partial f_t / \partial \ddot q = R_{wt}^\top J_r$.
    pub dqdd: &'a mut Matrix3xX<f64>,
}

/// A rigid arm with N revolute joints.
#[derive(Clone, Debug, PartialEq)]
pub enum Arm {
    /// The closed-form two-axis arm of MODEL.md.
    TwoAxis(TwoAxisArm),
    /// A general serial chain (URDF).
    Chain(SerialChain),
}

/// Scratch space for [`Arm`] evaluations, sized once for one arm.
#[derive(Clone, Debug)]
pub struct ArmData {
    chain: Option<ChainData>,
    /// The two-axis arm's sines and cosines of the last configuration.
    trig: TwoAxisTrig,
    /// The two-axis arm's sines and cosines kept at each shared configuration
    /// ([`Arm::keep_pass`]).
    kept_trig: [TwoAxisTrig; KEPT_PASSES],
}

impl ArmData {
    fn chain(&mut self) -> &mut ChainData {
        self.chain
            .as_mut()
            .expect("ArmData was made for a different arm")
    }
}

macro_rules! dispatch {
    ($self:ident, $d:ident, $a:ident => $two:expr, $c:ident => $chain:expr) => {
        match $self {
            Arm::TwoAxis($a) => {
                let $d = &mut $d.trig;
                $two
            }
            Arm::Chain($c) => {
                let $d = $d.chain();
                $chain
            }
        }
    };
}

impl Arm {
    /// Number of joints N.
    pub fn dof(&self) -> usize {
        match self {
            Arm::TwoAxis(_) => 2,
            Arm::Chain(c) => c.dof(),
        }
    }

    /// A workspace for this arm.
    pub fn new_data(&self) -> ArmData {
        ArmData {
            chain: match self {
                Arm::TwoAxis(_) => None,
                Arm::Chain(c) => Some(c.new_data()),
            },
            trig: TwoAxisTrig::new(),
            kept_trig: [TwoAxisTrig::new(); KEPT_PASSES],
        }
    }

    /// Gravitational acceleration g (m/s²), acting along world −z.
    pub fn gravity(&self) -> f64 {
        match self {
            Arm::TwoAxis(a) => a.params().g,
            Arm::Chain(c) => c.gravity(),
        }
    }

    /// Mass matrix $M_a(q)$ (N × N, symmetric positive definite).
    pub fn mass_matrix(&self, d: &mut ArmData, q: &[f64], m: &mut DMatrix<f64>) {
        dispatch!(self, d, a => a.mass_matrix(d, q, m), c => c.mass_matrix(d, q, m))
    }

    /// $M_a(q)$ into `m` and the bias torque $C(q,\dot q)\dot q + G(q)$ (the inverse
    /// dynamics at $\ddot q = 0$) into `tau`: what the forward dynamics needs, in one
    /// call (the two-axis arm shares its trigonometry; a chain makes one world-frame pass).
    #[inline]
    pub(crate) fn mass_matrix_and_bias(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], m: &mut DMatrix<f64>, tau: &mut [f64],
    ) {
        match self {
            Arm::TwoAxis(a) => a.mass_matrix_and_bias(&mut d.trig, q, qd, m, tau),
            Arm::Chain(c) => {
                c.mass_matrix_and_bias(d.chain(), q, qd, m, tau);
            }
        }
    }

    /// Keep what the last [`Self::mass_matrix_and_bias`] computed at its $q$ into `slot`
    /// ($<$ [`KEPT_PASSES`]): a chain's [`SerialChain::keep_pass`], the two-axis arm's
    /// sines and cosines (two `sin_cos`, most of what its mass matrix and bias cost).
    #[inline]
    pub(crate) fn keep_pass(&self, d: &mut ArmData, slot: usize) {
        match self {
            Arm::TwoAxis(_) => d.kept_trig[slot] = d.trig,
            Arm::Chain(c) => c.keep_pass(d.chain(), slot),
        }
    }

    /// The bias torque $C(q,\dot q)\dot q + G(q)$ at the $q$ kept in `slot` (after
    /// [`Self::keep_pass`] into it) and a new `qd`, leaving the arm's workspace as a
    /// fresh [`Self::mass_matrix_and_bias`] there would: a chain's
    /// [`SerialChain::bias_from_kept`], the two-axis arm's closed form on its kept
    /// sines and cosines.
    #[inline]
    pub(crate) fn bias_from_kept(&self, d: &mut ArmData, slot: usize, qd: &[f64], tau: &mut [f64]) {
        match self {
            Arm::TwoAxis(a) => {
                d.trig = d.kept_trig[slot];
                a.bias_from(&d.trig, qd, tau);
            }
            Arm::Chain(c) => c.bias_from_kept(d.chain(), slot, qd, tau),
        }
    }

    /// The arm's workspace as the evaluation kept in `slot` left it (after
    /// [`Self::keep_pass`] into it): a chain's [`SerialChain::restore_kept`], the two-axis
    /// arm's sines and cosines.
    #[inline]
    pub(crate) fn restore_kept(&self, d: &mut ArmData, slot: usize) {
        match self {
            Arm::TwoAxis(_) => d.trig = d.kept_trig[slot],
            Arm::Chain(c) => c.restore_kept(d.chain(), slot),
        }
    }

    /// Inverse dynamics $\tau = M_a(q)\ddot q + C(q,\dot q)\dot q + G(q)$ (length N).
    pub fn inverse_dynamics(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64],
    ) {
        dispatch!(self, d, a => a.inverse_dynamics(d, q, qd, qdd, tau),
                  c => c.inverse_dynamics(d, q, qd, qdd, tau))
    }

    /// Gravity torque $G(q)$ (length N).
    pub fn gravity_torque(&self, d: &mut ArmData, q: &[f64], g: &mut [f64]) {
        dispatch!(self, d, a => a.gravity_torque(d, q, g), c => c.gravity_torque(d, q, g))
    }

    /// Coriolis matrix $C(q,\dot q)$ from the Christoffel symbols, so that
    /// $\dot M_a - 2C$ is skew-symmetric (N × N).
    pub fn coriolis_matrix(&self, d: &mut ArmData, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) {
        dispatch!(self, d, a => a.coriolis_matrix(d, q, qd, c), ch => ch.coriolis_matrix(d, q, qd, c))
    }

    /// Partial derivatives of inverse dynamics at $(q,\dot q,\ddot q)$:
    /// `dq` = $\partial\tau/\partial q$, `dqd` = $\partial\tau/\partial\dot q$ (N × N each;
    /// $\partial\tau/\partial\ddot q = M_a$).
    pub fn inverse_dynamics_derivatives(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        dispatch!(self, d, a => a.inverse_dynamics_derivatives(d, q, qd, qdd, dq, dqd),
                  c => c.inverse_dynamics_derivatives(d, q, qd, qdd, dq, dqd))
    }

    /// [`Self::inverse_dynamics_derivatives`] right after [`Self::mass_matrix_and_bias`] at
    /// the same $(q, \dot q)$, which a chain continues instead of starting again.
    pub(crate) fn inverse_dynamics_derivatives_after_bias(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        dispatch!(self, d, a => a.inverse_dynamics_derivatives(d, q, qd, qdd, dq, dqd),
                  c => c.inverse_dynamics_derivatives_after_bias(d, q, qd, qdd, dq, dqd))
    }

    /// Potential energy of gravity $V(q)$ (J), with $G = \partial V/\partial q$.
    pub fn potential_energy(&self, d: &mut ArmData, q: &[f64]) -> f64 {
        dispatch!(self, d, a => a.potential_energy(d, q), c => c.potential_energy(d, q))
    }

    /// World pose of the tool frame: rotation $R_{wt}$ and position $p(q)$.
    pub fn tool_pose(&self, d: &mut ArmData, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
        dispatch!(self, d, a => a.tool_pose(d, q), c => c.tool_pose(d, q))
    }

    /// The tool frame's world rotation $R_{wt}(q)$, with the world axes $z_i$ of the joints
    /// in the columns of `axes` (3 × N): the angular Jacobian, $\omega_w = \sum_i z_i\dot q_i$.
    pub fn joint_axes(
        &self, d: &mut ArmData, q: &[f64], axes: &mut Matrix3xX<f64>,
    ) -> Matrix3<f64> {
        dispatch!(self, d, a => a.joint_axes(d, q, axes), c => c.joint_axes(d, q, axes))
    }

    /// [`Self::joint_axes`] right after an evaluation of the dynamics at `q`, which a
    /// chain reads its rotations and axes from.
    pub(crate) fn joint_axes_after_dynamics(
        &self, d: &mut ArmData, q: &[f64], axes: &mut Matrix3xX<f64>,
    ) -> Matrix3<f64> {
        dispatch!(self, d, a => a.joint_axes(d, q, axes), c => c.joint_axes_after_dynamics(d, q, axes))
    }

    /// Linear Jacobian $J_r = \partial p_r/\partial q$ (3 × N, world frame) of the point
    /// fixed at `r` in the tool frame ($r = 0$: the tool centre point).
    pub fn point_jacobian(
        &self, d: &mut ArmData, q: &[f64], r: &Vector3<f64>, j: &mut Matrix3xX<f64>,
    ) {
        dispatch!(self, d, a => a.point_jacobian(d, q, r, j), c => c.point_jacobian(d, q, r, j))
    }

    /// $\dot J_r(q,\dot q)\dot q$ of the point `r` (tool frame), in the world frame.
    pub fn point_acceleration_bias(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], r: &Vector3<f64>,
    ) -> Vector3<f64> {
        dispatch!(self, d, a => a.point_acceleration_bias(d, q, qd, r),
                  c => c.point_acceleration_bias(d, q, qd, r))
    }

    /// [`Self::specific_force`] right after [`Self::mass_matrix_and_bias`] at the same
    /// $(q, \dot q)$ (and, if it came between them,
    /// [`Self::inverse_dynamics_derivatives_after_bias`] at the same $\ddot q$), which a
    /// chain reads off its last pass.
    pub(crate) fn specific_force_after_bias(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        dispatch!(self, d, a => a.specific_force(d, q, qd, qdd, r, f, derivs),
                  c => c.specific_force_after_bias(d, q, qd, qdd, r, f, derivs))
    }

    /// Specific force at the point `r` of the tool frame, in tool-frame axes:
    /// $f_t = R_{wt}(q)^\top\,(J_r\ddot q + \dot J_r\dot q - g_w)$, $g_w = (0,0,-g)$ — the
    /// paper's (3.7) before the sensor's own rotation. With `derivs`, also its
    /// partial derivatives.
    pub fn specific_force(
        &self, d: &mut ArmData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        dispatch!(self, d, a => a.specific_force(d, q, qd, qdd, r, f, derivs),
                  c => c.specific_force(d, q, qd, qdd, r, f, derivs))
    }
}
