//! A serial chain of revolute joints on a fixed base, e.g. a six-axis robot from URDF.
//!
//! # Frames
//! Link 0 is the base, fixed at the world frame (x forward, z up). Joint $i$
//! ($i = 1 \dots N$) connects link $i-1$ (parent) to link $i$ (child); the child frame
//! sits at the joint and, relative to the parent frame,
//! $${}^{i-1}R_i(q_i) = R_{o,i}\,\mathrm{Rot}(a_i, q_i),\qquad {}^{i-1}p_i = p_{o,i},$$
//! with $R_{o,i}$, $p_{o,i}$ the joint origin (URDF `<origin>`) and $a_i$ the unit axis in
//! the child frame (URDF `<axis>`):
//! $\mathrm{Rot}(a,\theta) = \cos\theta\,E + \sin\theta\,[a]_\times + (1-\cos\theta)\,a a^\top$.
//! The tool frame is fixed in link $N$ at $(R_{Nt}, p_{Nt})$.
//!
//! # Algorithms
//! - Inverse dynamics by the recursive Newton–Euler algorithm (RNEA; Featherstone,
//!   *Rigid Body Dynamics Algorithms*, 2008, §5.3, here in its 3-vector form in link
//!   frames, Luh–Walker–Paul). Gravity enters as a base acceleration $-g_w = (0,0,g)$.
//!   Outward, with $R = {}^{i-1}R_i$ and $p = p_{o,i}$:
//!   $$\omega_i = R^\top\omega_{i-1} + a_i\dot q_i,\quad
//!   \dot\omega_i = R^\top\dot\omega_{i-1} + a_i\ddot q_i + (R^\top\omega_{i-1})\times a_i\dot q_i,$$
//!   $$\alpha_i = R^\top\big(\alpha_{i-1} + \dot\omega_{i-1}\times p + \omega_{i-1}\times(\omega_{i-1}\times p)\big),$$
//!   and inward, with the link's mass $m_i$, centre of mass $c_i$ and inertia $I_i$ about it,
//!   $$F_i = m_i(\alpha_i + \dot\omega_i\times c_i + \omega_i\times(\omega_i\times c_i)),\quad
//!   f_i = F_i + {}^iR_{i+1}f_{i+1},$$
//!   $$n_i = I_i\dot\omega_i + \omega_i\times I_i\omega_i + c_i\times F_i
//!   + {}^iR_{i+1}n_{i+1} + p_{o,i+1}\times{}^iR_{i+1}f_{i+1},\qquad \tau_i = a_i^\top n_i.$$
//! - $G(q)$ is the RNEA at $\dot q = \ddot q = 0$.
//! - What a filter evaluates at every step — $M(q)$ by the composite-rigid-body
//!   algorithm, the bias torque, and the exact derivatives of the inverse dynamics and
//!   of the accelerometer's specific force — comes from one world-frame pass with
//!   analytic derivatives (`arm/world.rs`).
//! - The Christoffel-symbol Coriolis matrix runs this module's RNEA on dual numbers
//!   ([`num_dual::Dual64`]), one seeded direction at a time ($N + 1$ passes); the same
//!   dual-number RNEA checks the analytic derivatives in the tests:
//!   $$C = \tfrac12\big(\dot M + Y - Y^\top\big),\qquad \dot M = \textstyle\sum_k \partial_k M\,\dot q_k,
//!   \quad Y_{ij} = \partial (M\dot q)_i/\partial q_j,$$
//!   which is $C_{ij} = \tfrac12\sum_k(\partial_k M_{ij} + \partial_j M_{ik} - \partial_i M_{jk})\dot q_k$.
//!
//! Nothing allocates after [`SerialChain::new_data`]: all per-link scratch lives in
//! [`ChainData`].

mod rnea;
mod turn;
mod validate;

use super::world::WorldPass;
use super::SpecificForceDerivatives;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};
use num_dual::Dual64;
#[cfg(test)]
use rnea::lift_m;
use rnea::Pass;
use turn::JointTurn;
use validate::{check_length_vec, check_rotation};
pub use validate::{INERTIA_LIMIT, LENGTH_LIMIT, MASS_LIMIT};

/// A revolute joint of a [`SerialChain`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    /// Joint name (URDF joint name), used in messages.
    pub name: String,
    /// $R_{o}$: rotation of the joint (child) frame at $q = 0$ in the parent-link frame.
    pub origin_rotation: Matrix3<f64>,
    /// $p_{o}$: position of the joint (child-frame origin) in the parent-link frame (m).
    pub origin_translation: Vector3<f64>,
    /// Unit rotation axis $a$ in the joint (child) frame.
    pub axis: Vector3<f64>,
}

/// The rigid body moved by one joint of a [`SerialChain`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainLink {
    /// Link name (URDF link name), used in messages.
    pub name: String,
    /// Mass $m$ (kg), > 0.
    pub mass: f64,
    /// Centre of mass $c$ in the link frame (m).
    pub com: Vector3<f64>,
    /// Inertia tensor $I$ about the centre of mass, in link-frame axes (kg m²):
    /// symmetric positive semi-definite.
    pub inertia: Matrix3<f64>,
}

/// A serial chain of $N \ge 1$ revolute joints on a fixed base (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain {
    joints: Vec<ChainJoint>,
    /// How each joint's frame turns, from `joints` (see [`JointTurn`]).
    turns: Vec<JointTurn>,
    links: Vec<ChainLink>,
    tool_rotation: Matrix3<f64>,
    tool_translation: Vector3<f64>,
    gravity: f64,
}

/// How many world passes a [`ChainData`] keeps for a batch's shared configurations
/// ([`SerialChain::keep_pass`]): a UKF's sigma points share the mean's $q_a$ at their
/// first RK4 stage and, some of them, the mean's second-stage $q_a$ at their second.
pub(crate) const KEPT_PASSES: usize = 2;

/// Scratch space for [`SerialChain`] evaluations, sized once by [`SerialChain::new_data`].
#[derive(Clone, Debug)]
pub struct ChainData {
    re: Pass<f64>,
    du: Pass<Dual64>,
    /// World rotation and position of each link frame.
    rot_w: Vec<Matrix3<f64>>,
    pos_w: Vec<Vector3<f64>>,
    /// $Y = \partial(M\dot q)/\partial q$ for the Coriolis matrix (N × N).
    y: DMatrix<f64>,
    /// The world-frame pass of the mass matrix and the analytic derivatives.
    world: WorldPass,
    /// The passes kept by [`SerialChain::keep_pass`].
    kept: [WorldPass; KEPT_PASSES],
    /// Torques of that pass (length N).
    tau_w: Vec<f64>,
}

impl SerialChain {
    /// Build a chain of `joints.len()` revolute joints; `links[i]` is moved by `joints[i]`.
    /// The tool frame sits at (`tool_rotation`, `tool_translation`) in the last link frame;
    /// gravity `gravity` (m/s², ≥ 0) acts along world −z.
    ///
    /// Errors name the offending joint or link: [`Error::InvalidParameter`] for a
    /// non-unit axis, an improper rotation, a mass ≤ 0, an inertia that is not symmetric
    /// positive semi-definite or anything non-finite; [`Error::Description`] for an empty
    /// chain or lengths that disagree.
    pub fn new(
        joints: Vec<ChainJoint>, links: Vec<ChainLink>, tool_rotation: Matrix3<f64>,
        tool_translation: Vector3<f64>, gravity: f64,
    ) -> Result<Self> {
        if joints.is_empty() || joints.len() != links.len() {
            return Err(Error::Description {
                source_name: "serial chain".into(),
                reason: format!(
                    "{} joints and {} links: need at least one joint and one link per joint",
                    joints.len(),
                    links.len()
                ),
            });
        }
        for j in &joints {
            j.validate()?;
        }
        for l in &links {
            l.validate()?;
        }
        check_rotation("tool rotation".into(), &tool_rotation)?;
        check_length_vec("tool translation".into(), &tool_translation)?;
        if !(gravity.is_finite() && gravity >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "gravity".into(),
                value: gravity,
                reason: "must be finite and >= 0",
            });
        }
        let turns = joints.iter().map(JointTurn::of).collect();
        Ok(Self {
            joints,
            turns,
            links,
            tool_rotation,
            tool_translation,
            gravity,
        })
    }

    /// The joints, base to tool.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The links; `links()[i]` is moved by `joints()[i]`.
    pub fn links(&self) -> &[ChainLink] {
        &self.links
    }

    /// Rotation $R_{Nt}$ of the tool frame in the last link frame.
    pub fn tool_rotation(&self) -> &Matrix3<f64> {
        &self.tool_rotation
    }

    /// Position $p_{Nt}$ of the tool frame in the last link frame (m).
    pub fn tool_translation(&self) -> &Vector3<f64> {
        &self.tool_translation
    }

    /// The same chain with link `link_index` (0-based) `factor` times as heavy: its mass
    /// and its inertia scaled, its centre of mass kept (e.g. a "m2 +5 %" model error is
    /// `scale_link_mass(1, 1.05)`).
    pub fn scale_link_mass(&self, link_index: usize, factor: f64) -> Result<Self> {
        if link_index >= self.links.len() {
            return Err(Error::InvalidParameter {
                name: "link index".into(),
                value: link_index as f64,
                reason: "is not a link of the chain",
            });
        }
        if !(factor.is_finite() && factor > 0.0) {
            return Err(Error::InvalidParameter {
                name: format!("mass factor of link '{}'", self.links[link_index].name),
                value: factor,
                reason: "must be finite and > 0",
            });
        }
        let mut links = self.links.clone();
        links[link_index].mass *= factor;
        links[link_index].inertia *= factor;
        self.with_links(links)
    }

    /// The same joints, tool and gravity with other links (validated).
    fn with_links(&self, links: Vec<ChainLink>) -> Result<Self> {
        Self::new(
            self.joints.clone(),
            links,
            self.tool_rotation,
            self.tool_translation,
            self.gravity,
        )
    }

    /// The same chain with link `link_index`'s centre of mass at `value` (m) along
    /// `axis` (0, 1, 2) of its frame, its inertia about the centre unchanged (a payload
    /// mounted further out).
    pub fn with_link_com(&self, link_index: usize, axis: usize, value: f64) -> Result<Self> {
        self.with_link_axis_edited(link_index, axis, |link| link.com[axis] = value)
    }

    /// The same chain with link `link_index`'s moment of inertia about its centre of mass
    /// about `axis` (0, 1, 2) of its frame set to `value` (kg m²), the rest of its inertia
    /// tensor unchanged; validated as a URDF's inertia is.
    pub fn with_link_inertia(&self, link_index: usize, axis: usize, value: f64) -> Result<Self> {
        self.with_link_axis_edited(link_index, axis, |link| link.inertia[(axis, axis)] = value)
    }

    /// The same chain with `edit` applied to link `link_index` (an edit along `axis`,
    /// 0, 1 or 2 of its frame), validated.
    fn with_link_axis_edited(
        &self, link_index: usize, axis: usize, edit: impl FnOnce(&mut ChainLink),
    ) -> Result<Self> {
        if link_index >= self.links.len() || axis > 2 {
            return Err(Error::InvalidParameter {
                name: "link index or axis".into(),
                value: link_index as f64,
                reason: "is not a link of the chain (or the axis is not 0, 1, 2)",
            });
        }
        let mut links = self.links.clone();
        edit(&mut links[link_index]);
        self.with_links(links)
    }

    /// Number of joints N.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// $R_{w,i} = R_{w,i-1}\,R_{o,i}\,\mathrm{Rot}(a_i, q_i)$ from `r` $= R_{w,i-1}$ (the sine
    /// and cosine inlined, [`super::trig`]).
    #[inline(always)]
    pub(super) fn link_rotation(&self, i: usize, r: &Matrix3<f64>, q: f64) -> Matrix3<f64> {
        self.turns[i].apply(&self.joints[i], r, super::trig::sin_cos(q))
    }

    /// The world axis $z_i = R_{wi}\,a_i$ of joint `i` from its link's world rotation `r`:
    /// for a principal axis $a = \pm e_k$ that is $\pm$ column $k$ of `r`, with no
    /// product (the same values; a zero may differ in its sign). That column is the one
    /// the joint's own turn leaves alone, so it stays finite for a non-finite $q_i$,
    /// where the product would be NaN.
    #[inline(always)]
    pub(super) fn world_axis(&self, i: usize, r: &Matrix3<f64>) -> Vector3<f64> {
        match self.turns[i].principal {
            Some((k, sign)) => r.column(k) * sign,
            None => r * self.joints[i].axis,
        }
    }

    /// A workspace for this chain.
    pub fn new_data(&self) -> ChainData {
        let n = self.dof();
        ChainData {
            re: Pass::new(n),
            du: Pass::new(n),
            rot_w: vec![Matrix3::identity(); n],
            pos_w: vec![Vector3::zeros(); n],
            y: DMatrix::zeros(n, n),
            world: WorldPass::new(n),
            kept: std::array::from_fn(|_| WorldPass::new(n)),
            tau_w: vec![0.0; n],
        }
    }

    /// Gravitational acceleration g (m/s²), along world −z.
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// World poses of the link frames into `d.rot_w`, `d.pos_w`.
    fn world_poses(&self, d: &mut ChainData, q: &[f64]) {
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for (i, j) in self.joints.iter().enumerate() {
            p += r * j.origin_translation;
            r = self.link_rotation(i, &r, q[i]);
            d.rot_w[i] = r;
            d.pos_w[i] = p;
        }
    }

    fn check_sizes(&self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        let n = self.dof();
        debug_assert_eq!(
            q.len(),
            n,
            "q has length {}, the chain has {n} joints",
            q.len()
        );
        debug_assert!(qd.is_empty() || qd.len() == n, "q̇ has length {}", qd.len());
        debug_assert!(
            qdd.is_empty() || qdd.len() == n,
            "q̈ has length {}",
            qdd.len()
        );
    }

    // ---------------------------------------------------------------- public evaluations

    /// Mass matrix $M(q)$ into `m` (N × N, symmetric positive definite) by the
    /// composite-rigid-body algorithm (`arm/world.rs`).
    ///
    /// # Panics
    /// If `m` is not N × N.
    pub fn mass_matrix(&self, d: &mut ChainData, q: &[f64], m: &mut DMatrix<f64>) {
        self.check_sizes(q, &[], &[]);
        self.world_kinematics(&mut d.world, q);
        self.world_mass_matrix(&mut d.world, m);
    }

    /// $M(q)$ into `m` and the bias torque $C(q,\dot q)\dot q + G(q)$ into `tau`: one
    /// world-frame pass for what the forward dynamics needs.
    pub(crate) fn mass_matrix_and_bias(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], m: &mut DMatrix<f64>, tau: &mut [f64],
    ) {
        self.check_sizes(q, qd, &[]);
        let w = &mut d.world;
        self.world_kinematics(w, q);
        self.world_mass_matrix(w, m);
        self.world_dynamics(w, qd, None, tau);
    }

    /// Keep the last world pass (after [`Self::mass_matrix_and_bias`] at some
    /// $(q, \dot q)$) as pass `slot` ($<$ [`KEPT_PASSES`]) for [`Self::bias_from_kept`]
    /// and [`Self::restore_kept`].
    pub(crate) fn keep_pass(&self, d: &mut ChainData, slot: usize) {
        // the kinematics always (a pass kept by an earlier batch at the same q must not
        // stand in for this one's)
        d.kept[slot].copy_kinematics_from(&d.world);
        d.kept[slot].copy_motion_from(&d.world);
    }

    /// The kinematics kept in `slot` into the last world pass, unless it has them
    /// already (the last evaluation was at the same $q$).
    fn kinematics_from_kept(d: &mut ChainData, slot: usize) {
        if !d.world.has_poses_of(&d.kept[slot]) {
            d.world.copy_kinematics_from(&d.kept[slot]);
        }
    }

    /// The bias torque of [`Self::mass_matrix_and_bias`] at $(q, \dot q)$ into `tau`, the
    /// pass continued from the kinematics kept in `slot` at this same $q$ (the caller
    /// has checked that it is): the same numbers without the poses, screws and inertias
    /// again (nor their copy, when the last pass was at this $q$ too).
    pub(crate) fn bias_from_kept(
        &self, d: &mut ChainData, slot: usize, qd: &[f64], tau: &mut [f64],
    ) {
        Self::kinematics_from_kept(d, slot);
        self.world_dynamics(&mut d.world, qd, None, tau);
    }

    /// The pass kept in `slot` back as the last world pass, for an evaluation at the
    /// same $(q, \dot q)$ (the caller has checked that it is, and keeps its torques):
    /// what reads the pass after the dynamics (the specific force, the joint axes) then
    /// reads the numbers a pass of its own would have made.
    pub(crate) fn restore_kept(&self, d: &mut ChainData, slot: usize) {
        Self::kinematics_from_kept(d, slot);
        d.world.copy_motion_from(&d.kept[slot]);
    }

    /// Mass matrix by N RNEA passes ($\dot q = 0$, $\ddot q = e_j$, no gravity): an
    /// independent check of the composite-rigid-body algorithm.
    #[cfg(test)]
    pub(crate) fn mass_matrix_by_rnea(&self, d: &mut ChainData, q: &[f64], m: &mut DMatrix<f64>) {
        let s = &mut d.re;
        s.q.copy_from_slice(q);
        self.rotations(s);
        for j in 0..self.dof() {
            self.mass_column(s, j);
            for i in 0..self.dof() {
                m[(i, j)] = s.tau[i];
            }
        }
    }

    /// Inverse dynamics $\tau = M(q)\ddot q + C(q,\dot q)\dot q + G(q)$ into `tau`
    /// (length N), by the RNEA.
    pub fn inverse_dynamics(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64],
    ) {
        self.check_sizes(q, qd, qdd);
        let s = &mut d.re;
        self.outward_at(s, q, qd, qdd);
        self.inward(s);
        tau.copy_from_slice(&s.tau);
    }

    /// Gravity torque $G(q) = \partial V/\partial q$ into `g` (length N): the RNEA at rest.
    pub fn gravity_torque(&self, d: &mut ChainData, q: &[f64], g: &mut [f64]) {
        self.check_sizes(q, &[], &[]);
        let s = &mut d.re;
        s.q.copy_from_slice(q);
        s.qd.fill(0.0);
        s.qdd.fill(0.0);
        self.rotations(s);
        self.outward(s, self.base_acc(true));
        self.inward(s);
        g.copy_from_slice(&s.tau);
    }

    /// Coriolis matrix $C(q,\dot q)$ of the Christoffel symbols into `c` (N × N), so that
    /// $\dot M - 2C$ is skew-symmetric and $C\dot q$ is the velocity term of the inverse
    /// dynamics: $C = \tfrac12(\dot M + Y - Y^\top)$ with $Y = \partial(M\dot q)/\partial q$,
    /// from N + 1 dual-number passes.
    pub fn coriolis_matrix(&self, d: &mut ChainData, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) {
        self.check_sizes(q, qd, &[]);
        let n = self.dof();
        let s = &mut d.du;
        // Ṁ: the mass matrix along q(t) = q + t q̇
        for i in 0..n {
            s.q[i] = Dual64::new(q[i], qd[i]);
        }
        self.rotations(s);
        for j in 0..n {
            self.mass_column(s, j);
            for i in 0..n {
                c[(i, j)] = 0.5 * s.tau[i].eps;
            }
        }
        // Y: ∂/∂q_j of M(q) q̇ = RNEA(q, 0, q̇) without gravity
        for j in 0..n {
            for i in 0..n {
                s.q[i] = Dual64::new(q[i], if i == j { 1.0 } else { 0.0 });
                s.qd[i] = Dual64::from_re(0.0);
                s.qdd[i] = Dual64::from_re(qd[i]);
            }
            self.rotations(s);
            self.outward(s, Vector3::zeros());
            self.inward(s);
            for i in 0..n {
                d.y[(i, j)] = s.tau[i].eps;
            }
        }
        for j in 0..n {
            for i in 0..n {
                c[(i, j)] += 0.5 * (d.y[(i, j)] - d.y[(j, i)]);
            }
        }
    }

    /// Exact partial derivatives of the inverse dynamics at $(q,\dot q,\ddot q)$ into `dq`
    /// ($\partial\tau/\partial q$) and `dqd` ($\partial\tau/\partial\dot q$), N × N each,
    /// analytically in one world-frame pass (`arm/world.rs`).
    pub fn inverse_dynamics_derivatives(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        self.check_sizes(q, qd, qdd);
        let w = &mut d.world;
        self.world_kinematics(w, q);
        self.world_dynamics(w, qd, Some(qdd), &mut d.tau_w);
        self.world_dynamics_derivatives(w, dq, dqd);
    }

    /// [`Self::inverse_dynamics_derivatives`] right after [`Self::mass_matrix_and_bias`]
    /// at the same $(q, \dot q)$: its world-frame pass continued to $\ddot q$ instead of a
    /// new one.
    pub(crate) fn inverse_dynamics_derivatives_after_bias(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        let w = &mut d.world;
        debug_assert!(w.is_at(q, qd), "the last world pass was not at (q, q̇)");
        if !w.has_acceleration() {
            self.world_add_acceleration(w, qdd);
        }
        self.world_forces(w, &mut d.tau_w);
        self.world_dynamics_derivatives(w, dq, dqd);
    }

    /// [`Self::inverse_dynamics_derivatives`] from 2N dual-number RNEA passes: an
    /// independent check of the analytic formulas.
    #[cfg(test)]
    pub(crate) fn inverse_dynamics_derivatives_by_dual_numbers(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        self.check_sizes(q, qd, qdd);
        let n = self.dof();
        let s = &mut d.du;
        Self::load_dual(s, q, qd, qdd);
        for j in 0..n {
            s.q[j].eps = 1.0;
            self.rotations(s);
            s.q[j].eps = 0.0;
            self.outward(s, self.base_acc(true));
            self.inward(s);
            for i in 0..n {
                dq[(i, j)] = s.tau[i].eps;
            }
        }
        self.rotations(s);
        for j in 0..n {
            s.qd[j].eps = 1.0;
            self.outward(s, self.base_acc(true));
            s.qd[j].eps = 0.0;
            self.inward(s);
            for i in 0..n {
                dqd[(i, j)] = s.tau[i].eps;
            }
        }
    }

    /// Potential energy of gravity $V(q) = \sum_i m_i\,g\,z_{c,i}(q)$ (J), $z_{c,i}$ the world
    /// height of link $i$'s centre of mass; $G = \partial V/\partial q$.
    pub fn potential_energy(&self, d: &mut ChainData, q: &[f64]) -> f64 {
        self.check_sizes(q, &[], &[]);
        self.world_poses(d, q);
        let mut v = 0.0;
        for (i, l) in self.links.iter().enumerate() {
            let com = d.pos_w[i] + d.rot_w[i] * l.com;
            v += l.mass * self.gravity * com.z;
        }
        v
    }

    /// World pose of the tool frame: $R_{wt} = R_{wN}R_{Nt}$ and
    /// $p = p_{wN} + R_{wN}p_{Nt}$.
    pub fn tool_pose(&self, d: &mut ChainData, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
        self.check_sizes(q, &[], &[]);
        self.world_poses(d, q);
        let n = self.dof() - 1;
        let (r, p) = (d.rot_w[n], d.pos_w[n]);
        (r * self.tool_rotation, p + r * self.tool_translation)
    }

    /// $R_{wt}(q)$, and the world axis $z_i = R_{wi}a_i$ of each joint in column $i$ of
    /// `axes` (3 × N).
    pub fn joint_axes(
        &self, d: &mut ChainData, q: &[f64], axes: &mut Matrix3xX<f64>,
    ) -> Matrix3<f64> {
        self.check_sizes(q, &[], &[]);
        self.world_poses(d, q);
        for i in 0..self.dof() {
            axes.set_column(i, &self.world_axis(i, &d.rot_w[i]));
        }
        d.rot_w[self.dof() - 1] * self.tool_rotation
    }

    /// [`Self::joint_axes`] read from the world pass of the dynamics if it was made at
    /// this same `q` (the gyro right after the accelerometer), which holds the same
    /// rotations and axes computed the same way; else as [`Self::joint_axes`].
    pub(crate) fn joint_axes_after_dynamics(
        &self, d: &mut ChainData, q: &[f64], axes: &mut Matrix3xX<f64>,
    ) -> Matrix3<f64> {
        let w = &d.world;
        if !w.has_poses_at(q) {
            return self.joint_axes(d, q, axes);
        }
        for i in 0..self.dof() {
            axes.set_column(i, &w.rotation_and_axis(i).1);
        }
        w.rotation_and_axis(self.dof() - 1).0 * self.tool_rotation
    }

    /// Linear Jacobian $J_r$ (3 × N, world frame) of the point fixed at `r` in the tool
    /// frame: column $i$ is $z_i \times (p_r - o_i)$ with $z_i$, $o_i$ the world axis and
    /// origin of joint $i$.
    pub fn point_jacobian(
        &self, d: &mut ChainData, q: &[f64], r: &Vector3<f64>, j: &mut Matrix3xX<f64>,
    ) {
        self.check_sizes(q, &[], &[]);
        self.world_poses(d, q);
        let n = self.dof() - 1;
        let point = d.pos_w[n] + d.rot_w[n] * (self.tool_translation + self.tool_rotation * r);
        for (i, joint) in self.joints.iter().enumerate() {
            let z = d.rot_w[i] * joint.axis;
            j.set_column(i, &z.cross(&(point - d.pos_w[i])));
        }
    }

    /// $\dot J_r(q,\dot q)\,\dot q$ of the point `r` (tool frame), world frame: the point's
    /// acceleration at $\ddot q = 0$ without gravity.
    pub fn point_acceleration_bias(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], r: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.check_sizes(q, qd, &[]);
        let s = &mut d.re;
        s.q.copy_from_slice(q);
        s.qd.copy_from_slice(qd);
        s.qdd.fill(0.0);
        self.rotations(s);
        self.outward(s, Vector3::zeros());
        let a = self.point_acc(s, r);
        self.world_poses(d, q);
        d.rot_w[self.dof() - 1] * a
    }

    /// Specific force at the point `r` of the tool frame, in tool-frame axes (the paper's
    /// (3.7) before the sensor's own rotation):
    /// $f_t = R_{wt}^\top(J_r\ddot q + \dot J_r\dot q - g_w)$, $g_w = (0,0,-g)$; it is the
    /// outward pass with base acceleration $-g_w$, evaluated at the point.
    ///
    /// With `derivs`, also $\partial f_t/\partial q$, $\partial f_t/\partial\dot q$ and
    /// $\partial f_t/\partial\ddot q = R_{wt}^\top J_r$ (3 × N each), analytically in one
    /// world-frame pass (`arm/world.rs`).
    pub fn specific_force(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        self.check_sizes(q, qd, qdd);
        if derivs.is_none() {
            let s = &mut d.re;
            self.outward_at(s, q, qd, qdd);
            *f = self.tool_rotation.transpose() * self.point_acc(s, r);
            return;
        }
        let w = &mut d.world;
        self.world_kinematics(w, q);
        self.world_dynamics(w, qd, Some(qdd), &mut d.tau_w);
        self.world_specific_force(w, r, f, derivs);
    }

    /// [`Self::specific_force`] (with `derivs`, its derivatives) right after
    /// [`Self::mass_matrix_and_bias`] at the same $(q, \dot q)$ — or after
    /// [`Self::inverse_dynamics_derivatives_after_bias`] at the same $\ddot q$ — from that
    /// world-frame pass, continued to $\ddot q$ = `qdd` if it was not yet.
    pub(crate) fn specific_force_after_bias(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        let w = &mut d.world;
        debug_assert!(w.is_at(q, qd), "the last world pass was not at (q, q̇)");
        if !w.has_acceleration() {
            self.world_add_acceleration(w, qdd);
        }
        self.world_specific_force(w, r, f, derivs);
    }

    /// [`Self::specific_force`] with its derivatives from 2N dual-number passes: an
    /// independent check of the analytic formulas.
    #[cfg(test)]
    pub(crate) fn specific_force_by_dual_numbers(
        &self, d: &mut ChainData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        self.check_sizes(q, qd, qdd);
        let rt_tool = self.tool_rotation.transpose();
        {
            let s = &mut d.re;
            self.outward_at(s, q, qd, qdd);
            *f = rt_tool * self.point_acc(s, r);
        }
        let Some(derivs) = derivs else { return };
        let n = self.dof();
        let s = &mut d.du;
        Self::load_dual(s, q, qd, qdd);
        let rt_tool_d = lift_m::<Dual64>(&rt_tool);
        for j in 0..n {
            s.q[j].eps = 1.0;
            self.rotations(s);
            s.q[j].eps = 0.0;
            self.outward(s, self.base_acc(true));
            let df = rt_tool_d * self.point_acc(s, r);
            derivs.dq.set_column(j, &df.map(|v| v.eps));
        }
        self.rotations(s);
        for j in 0..n {
            s.qd[j].eps = 1.0;
            self.outward(s, self.base_acc(true));
            s.qd[j].eps = 0.0;
            let df = rt_tool_d * self.point_acc(s, r);
            derivs.dqd.set_column(j, &df.map(|v| v.eps));
        }
        self.world_poses(d, q);
        let last = n - 1;
        let point =
            d.pos_w[last] + d.rot_w[last] * (self.tool_translation + self.tool_rotation * r);
        let r_tw = (d.rot_w[last] * self.tool_rotation).transpose();
        for (j, joint) in self.joints.iter().enumerate() {
            let z = d.rot_w[j] * joint.axis;
            derivs
                .dqdd
                .set_column(j, &(r_tw * z.cross(&(point - d.pos_w[j]))));
        }
    }
}
