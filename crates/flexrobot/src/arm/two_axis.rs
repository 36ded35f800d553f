//! The closed-form two-axis arm of MODEL.md (axes 2 and 3 of an industrial robot).
//!
//! Both joints rotate about world +y; a positive rotation turns +z towards +x. With the
//! planar rotation $R(\theta)(x,z) = (x\cos\theta + z\sin\theta,\ -x\sin\theta + z\cos\theta)$
//! and $\varphi = q_1 + q_2$, a point fixed at $w$ in the link-2 (tool) frame sits at
//! $p = R(q_1)(0, l_1) + R(\varphi)\,w$, so the tool centre point is
//! $p = (l_1\sin q_1 + l_2\cos\varphi,\ l_1\cos q_1 - l_2\sin\varphi)$.
//!
//! The Lagrangian of the two rigid links gives, with $a = m_2 l_1 c_2 l_2$,
//! $A_1 = I_1 + m_1 c_1^2 l_1^2 + m_2 l_1^2$, $B = I_2 + m_2 c_2^2 l_2^2$ and $h = -a\cos q_2$:
//!
//! $$M_a = \begin{pmatrix} A_1 + B - 2a\sin q_2 & B - a\sin q_2\\ B - a\sin q_2 & B\end{pmatrix},\quad
//! C = \begin{pmatrix} h\dot q_2 & h(\dot q_1+\dot q_2)\\ -h\dot q_1 & 0\end{pmatrix},$$
//! $$V = g\,(m_1c_1l_1\cos q_1 + m_2(l_1\cos q_1 - c_2 l_2\sin\varphi)),\quad G = \partial V/\partial q.$$

use super::SpecificForceDerivatives;
use crate::error::{Error, Result};
use crate::params::{check_fields, check_non_negative};
use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector2, Vector3};

/// Geometry and inertia of the two-axis arm (SI units).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TwoAxisParams {
    /// Shoulder → elbow length $l_1$ (m).
    pub l1: f64,
    /// Elbow → tool centre point length $l_2$ (m).
    pub l2: f64,
    /// Link masses (kg); link 2 includes wrist, tool and payload.
    pub m1: f64,
    /// Mass of link 2 (kg).
    pub m2: f64,
    /// Centre of mass of link 1 at $c_1 l_1$ from its joint.
    pub c1: f64,
    /// Centre of mass of link 2 at $c_2 l_2$ from its joint.
    pub c2: f64,
    /// Inertia of link 1 about y through its centre of mass (kg m²).
    pub i1: f64,
    /// Inertia of link 2 about y through its centre of mass (kg m²).
    pub i2: f64,
    /// Gravitational acceleration (m/s²), along −z.
    pub g: f64,
}

impl TwoAxisParams {
    /// The nominal arm of MODEL.md.
    pub const NOMINAL: TwoAxisParams = TwoAxisParams {
        l1: 1.10,
        l2: 1.40,
        m1: 90.0,
        m2: 80.0,
        c1: 0.5,
        c2: 0.5,
        i1: 12.0,
        i2: 15.0,
        g: 9.81,
    };

    /// Check that every parameter is finite and physically admissible.
    pub fn validate(&self) -> Result<()> {
        check_fields!(check_positive(self, "arm": l1, l2, m1, m2, i1, i2))?;
        // and not beyond any robot (the chain's limits): near f64's range they overflow
        use super::chain::{INERTIA_LIMIT, LENGTH_LIMIT, MASS_LIMIT};
        for (name, value, limit, reason) in [
            ("l1", self.l1, LENGTH_LIMIT, "must be at most 1e3 m"),
            ("l2", self.l2, LENGTH_LIMIT, "must be at most 1e3 m"),
            ("m1", self.m1, MASS_LIMIT, "must be at most 1e6 kg"),
            ("m2", self.m2, MASS_LIMIT, "must be at most 1e6 kg"),
            ("i1", self.i1, INERTIA_LIMIT, "must be at most 1e6 kg m²"),
            ("i2", self.i2, INERTIA_LIMIT, "must be at most 1e6 kg m²"),
        ] {
            if value > limit {
                return Err(Error::InvalidParameter {
                    name: format!("arm {name}"),
                    value,
                    reason,
                });
            }
        }
        for (name, value) in [("c1", self.c1), ("c2", self.c2)] {
            if !(value.is_finite() && (0.0..=1.0).contains(&value)) {
                return Err(Error::InvalidParameter {
                    name: format!("arm {name}"),
                    value,
                    reason: "must be finite and in [0, 1]",
                });
            }
        }
        check_non_negative(&[("arm g", self.g)])
    }
}

impl Default for TwoAxisParams {
    fn default() -> Self {
        Self::NOMINAL
    }
}

/// The closed-form two-axis arm.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoAxisArm {
    p: TwoAxisParams,
    a1: f64,
    b: f64,
    a: f64,
}

/// The sines and cosines of one configuration, computed once and shared by every
/// evaluation at it (mass matrix, inverse dynamics, their derivatives, the specific
/// force): a filter evaluates $f$, $h$ and their Jacobians at the same $q$ several
/// times per sample, and sigma points differing only in velocities share $q$.
///
/// Keyed on the bits of $q$, so a hit returns exactly what a fresh evaluation would.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TwoAxisTrig {
    key: [u64; 2],
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    /// $\sin\varphi$, $\cos\varphi$ with $\varphi = q_1 + q_2$.
    sphi: f64,
    cphi: f64,
}

impl TwoAxisTrig {
    pub(crate) fn new() -> Self {
        let mut t = Self {
            key: [0; 2],
            s1: 0.0,
            c1: 0.0,
            s2: 0.0,
            c2: 0.0,
            sphi: 0.0,
            cphi: 0.0,
        };
        t.refresh(&[0.0, 0.0]);
        t
    }

    fn refresh(&mut self, q: &[f64]) {
        // the library's, not super::trig's: that one takes 4 % fewer instructions per
        // two-axis UKF step but its longer series no less time (criterion, 2026-12-21)
        (self.s1, self.c1) = q[0].sin_cos();
        (self.s2, self.c2) = q[1].sin_cos();
        // angle addition rather than a third sin_cos (a third of the time of a refresh);
        // it differs from sin_cos(q1 + q2) by a few ulp
        self.sphi = self.s1 * self.c2 + self.c1 * self.s2;
        self.cphi = self.c1 * self.c2 - self.s1 * self.s2;
        self.key = [q[0].to_bits(), q[1].to_bits()];
    }

    /// The values at `q` (length 2), recomputed only if `q` changed.
    #[inline]
    fn at(&mut self, q: &[f64]) -> &Self {
        if self.key != [q[0].to_bits(), q[1].to_bits()] {
            self.refresh(q);
        }
        self
    }
}

/// Planar rotation about +y acting on (x, z), by the angle whose sine and cosine are
/// `s`, `c`.
#[inline]
fn rot(s: f64, c: f64, v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(v.x * c + v.y * s, -v.x * s + v.y * c)
}

/// The generator: $\frac{d}{d\theta}R(\theta)v = R(\theta)Sv$, $S(x,z) = (z,-x)$.
#[inline]
fn skew(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(v.y, -v.x)
}

#[inline]
fn lift(v: Vector2<f64>) -> Vector3<f64> {
    Vector3::new(v.x, 0.0, v.y)
}

impl TwoAxisArm {
    /// Build the arm from validated parameters.
    pub fn new(p: TwoAxisParams) -> Result<Self> {
        p.validate()?;
        Ok(Self {
            a1: p.i1 + p.m1 * (p.c1 * p.l1).powi(2) + p.m2 * p.l1 * p.l1,
            b: p.i2 + p.m2 * (p.c2 * p.l2).powi(2),
            a: p.m2 * p.l1 * p.c2 * p.l2,
            p,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TwoAxisParams {
        &self.p
    }

    fn elbow(&self) -> Vector2<f64> {
        Vector2::new(0.0, self.p.l1)
    }

    fn offset(&self, r: &Vector3<f64>) -> Vector2<f64> {
        Vector2::new(self.p.l2 + r.x, r.z)
    }

    pub(super) fn mass_matrix(&self, t: &mut TwoAxisTrig, q: &[f64], m: &mut DMatrix<f64>) {
        let s2 = t.at(q).s2;
        let m12 = self.b - self.a * s2;
        let m = m.as_mut_slice();
        m[0] = self.a1 + self.b - 2.0 * self.a * s2;
        m[1] = m12;
        m[2] = m12;
        m[3] = self.b;
    }

    #[inline]
    fn gravity_from(&self, t: &TwoAxisTrig, g: &mut [f64]) {
        let p = &self.p;
        g[0] = -p.g * (p.m1 * p.c1 * p.l1 + p.m2 * p.l1) * t.s1 - p.g * p.m2 * p.c2 * p.l2 * t.cphi;
        g[1] = -p.g * p.m2 * p.c2 * p.l2 * t.cphi;
    }

    pub(super) fn gravity_torque(&self, t: &mut TwoAxisTrig, q: &[f64], g: &mut [f64]) {
        self.gravity_from(t.at(q), g);
    }

    pub(super) fn inverse_dynamics(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64],
    ) {
        let t = t.at(q);
        let h = -self.a * t.c2;
        let m11 = self.a1 + self.b - 2.0 * self.a * t.s2;
        let m12 = self.b - self.a * t.s2;
        self.gravity_from(t, tau);
        tau[0] += m11 * qdd[0] + m12 * qdd[1] + h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
        tau[1] += m12 * qdd[0] + self.b * qdd[1] - h * qd[0] * qd[0];
    }

    /// [`super::Arm::mass_matrix_and_bias`].
    #[inline]
    pub(super) fn mass_matrix_and_bias(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], m: &mut DMatrix<f64>, tau: &mut [f64],
    ) {
        let t = t.at(q);
        let m12 = self.b - self.a * t.s2;
        let m = m.as_mut_slice();
        m[0] = self.a1 + self.b - 2.0 * self.a * t.s2;
        m[1] = m12;
        m[2] = m12;
        m[3] = self.b;
        self.bias_from(t, qd, tau);
    }

    /// The bias torque $C(q,\dot q)\dot q + G(q)$ from the sines and cosines at $q$.
    #[inline(always)]
    pub(super) fn bias_from(&self, t: &TwoAxisTrig, qd: &[f64], tau: &mut [f64]) {
        let h = -self.a * t.c2;
        self.gravity_from(t, tau);
        tau[0] += h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
        tau[1] -= h * qd[0] * qd[0];
    }

    pub(super) fn coriolis_matrix(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>,
    ) {
        let h = -self.a * t.at(q).c2;
        c[(0, 0)] = h * qd[1];
        c[(0, 1)] = h * (qd[0] + qd[1]);
        c[(1, 0)] = -h * qd[0];
        c[(1, 1)] = 0.0;
    }

    pub(super) fn inverse_dynamics_derivatives(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], qdd: &[f64], dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        let p = &self.p;
        let t = t.at(q);
        let h = -self.a * t.c2;
        let dh = self.a * t.s2; // ∂h/∂q2
        let g2 = p.g * p.m2 * p.c2 * p.l2;
        let gs = g2 * t.sphi;
        // ∂G/∂q
        let dq = dq.as_mut_slice();
        dq[0] = -p.g * (p.m1 * p.c1 * p.l1 + p.m2 * p.l1) * t.c1 + gs;
        dq[1] = gs;
        // ∂(M q̈)/∂q2 = [2h q̈1 + h q̈2, h q̈1]  (∂M11/∂q2 = 2h, ∂M12/∂q2 = h)
        dq[2] = 2.0 * h * qdd[0] + h * qdd[1] + dh * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]) + gs;
        dq[3] = h * qdd[0] - dh * qd[0] * qd[0] + gs;
        let dqd = dqd.as_mut_slice();
        dqd[0] = 2.0 * h * qd[1];
        dqd[1] = -2.0 * h * qd[0];
        dqd[2] = 2.0 * h * (qd[0] + qd[1]);
        dqd[3] = 0.0;
    }

    pub(super) fn potential_energy(&self, t: &mut TwoAxisTrig, q: &[f64]) -> f64 {
        let p = &self.p;
        let t = t.at(q);
        p.g * (p.m1 * p.c1 * p.l1 * t.c1 + p.m2 * (p.l1 * t.c1 - p.c2 * p.l2 * t.sphi))
    }

    pub(super) fn tool_pose(&self, t: &mut TwoAxisTrig, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
        let t = t.at(q);
        let (s, c) = (t.sphi, t.cphi);
        let r = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        let p = rot(t.s1, t.c1, self.elbow()) + rot(s, c, Vector2::new(self.p.l2, 0.0));
        (r, lift(p))
    }

    /// Both joints turn about the world y axis: $z_1 = z_2 = e_y$.
    pub(super) fn joint_axes(
        &self, t: &mut TwoAxisTrig, q: &[f64], axes: &mut Matrix3xX<f64>,
    ) -> Matrix3<f64> {
        for mut c in axes.column_iter_mut() {
            c.copy_from(&Vector3::y());
        }
        self.tool_pose(t, q).0
    }

    pub(super) fn point_jacobian(
        &self, t: &mut TwoAxisTrig, q: &[f64], r: &Vector3<f64>, j: &mut Matrix3xX<f64>,
    ) {
        let t = t.at(q);
        let w = self.offset(r);
        let c2 = rot(t.sphi, t.cphi, skew(w));
        let c1 = rot(t.s1, t.c1, skew(self.elbow())) + c2;
        j.set_column(0, &lift(c1));
        j.set_column(1, &lift(c2));
    }

    pub(super) fn point_acceleration_bias(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], r: &Vector3<f64>,
    ) -> Vector3<f64> {
        let t = t.at(q);
        let phid = qd[0] + qd[1];
        let w = self.offset(r);
        lift(-qd[0] * qd[0] * rot(t.s1, t.c1, self.elbow()) - phid * phid * rot(t.sphi, t.cphi, w))
    }

    /// (3.7) in the tool frame:
    /// $f_t = R(-q_2)(\ddot q_1 S e - \dot q_1^2 e) + \ddot\varphi S w - \dot\varphi^2 w + R(-\varphi)(0, g)$.
    pub(super) fn specific_force(
        &self, t: &mut TwoAxisTrig, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
        f: &mut Vector3<f64>, derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        let t = t.at(q);
        // R(−q₂) and R(−φ): sin is odd, cos even
        let (s2, c2) = (-t.s2, t.c2);
        let (sp, cp) = (-t.sphi, t.cphi);
        let phid = qd[0] + qd[1];
        let phidd = qdd[0] + qdd[1];
        let e = self.elbow();
        let w = self.offset(r);
        let gv = Vector2::new(0.0, self.p.g);
        let se = skew(e);
        let sw = skew(w);
        let v1 = qdd[0] * se - qd[0] * qd[0] * e;
        let t1 = rot(s2, c2, v1);
        let t3 = rot(sp, cp, gv);
        *f = lift(t1 + phidd * sw - phid * phid * w + t3);
        if let Some(d) = derivs {
            let dt3 = -rot(sp, cp, skew(gv));
            d.dq.set_column(0, &lift(dt3));
            d.dq.set_column(1, &lift(-rot(s2, c2, skew(v1)) + dt3));
            let dphid = -2.0 * phid * w;
            d.dqd
                .set_column(0, &lift(rot(s2, c2, -2.0 * qd[0] * e) + dphid));
            d.dqd.set_column(1, &lift(dphid));
            d.dqdd.set_column(0, &lift(rot(s2, c2, se) + sw));
            d.dqdd.set_column(1, &lift(sw));
        }
    }
}
