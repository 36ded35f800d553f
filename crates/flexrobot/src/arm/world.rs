//! World-frame spatial algebra for a [`SerialChain`]: the composite-rigid-body mass
//! matrix, the bias torque, and the analytic derivatives of the inverse dynamics and of
//! the specific force — what a filter evaluates at every step.
//!
//! # Notation (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2, in the
//! fixed world frame)
//! A motion vector is $m = (\omega; v)$, $v$ the velocity of the body point at the world
//! origin; a force vector $f = (n; f)$, $n$ the moment about the world origin. The cross
//! products are $m\times m' = (\omega\times\omega';\ \omega\times v' + v\times\omega')$ and
//! $m\times^* f = (\omega\times n + v\times f;\ \omega\times f)$, so
//! $(m\times m')\cdot f = -m'\cdot(m\times^* f)$.
//!
//! Joint $i$ turns about the world axis $z_i$ through the world point $o_i$:
//! $S_i = (z_i;\ o_i\times z_i)$. With $v_0 = 0$ and $a_0 = (0;\ -g_w)$ (gravity as a base
//! acceleration),
//! $$v_i = v_{i-1} + S_i\dot q_i,\quad a_i = a_{i-1} + S_i\ddot q_i + \dot S_i\dot q_i,
//!   \quad \dot S_i = v_{i-1}\times S_i,$$
//! $$f_i = I_i a_i + v_i\times^* I_i v_i,\qquad F_i = \textstyle\sum_{k\ge i} f_k,
//!   \qquad \tau_i = S_i\cdot F_i,$$
//! $I_i$ the link's spatial inertia about the world origin. The mass matrix is the
//! composite-rigid-body algorithm's $M_{kj} = S_k^\top I^c_{\max(k,j)} S_j$ with
//! $I^c_k = \sum_{i\ge k} I_i$ (Featherstone §6.2).
//!
//! # Derivatives of the inverse dynamics
//! The analytic route of Carpentier & Mansard (*Analytical derivatives of rigid body
//! dynamics algorithms*, RSS 2018), written out for a chain. Turning joint $j$ by
//! $\delta$ moves links $i \ge j$ rigidly about $S_j$, which itself moves with link
//! $j-1$ (write $p = j-1$):
//! $$\partial_{q_j} v_i = S_j\times(v_i - v_p),\qquad
//!   \partial_{q_j} a_i = \dot S_j\times(v_i - v_p) + S_j\times(a_i - a_p),$$
//! $\partial_{q_j} I_i = S_j\times^* I_i - I_i\,S_j\times$ and
//! $\partial_{q_j} S_k = S_j\times S_k$ for $i, k \ge j$. The rigid part of the motion
//! changes $f_i$ by $S_j\times^* f_i$, which cancels against $\partial S_k$ in
//! $\tau_k = S_k\cdot F_k$; what is left is linear in three motion vectors of joint $j$,
//! $c_1 = \dot S_j$, $c_2 = -(\dot S_j\times v_p + S_j\times a_p)$,
//! $c_3 = -S_j\times v_p$:
//! $$\partial_{q_j} f_i = S_j\times^* f_i + I_i c_2 + B_i c_3 - I_i (v_i\times) c_1,\qquad
//!   B_i m = m\times^*(I_i v_i) + v_i\times^* I_i m .$$
//! With the composites $B^c_k = \sum_{i\ge k}B_i$, $Y^c_k = \sum_{i\ge k} I_i(v_i\times)$,
//! $$\frac{\partial\tau_k}{\partial q_j} = \begin{cases}
//!   S_k^\top\big(I^c_k c_2 + B^c_k c_3 - Y^c_k c_1\big) & k \ge j\\
//!   S_k^\top\big(S_j\times^* F_j + I^c_j c_2 + B^c_j c_3 - Y^c_j c_1\big) & k < j,
//! \end{cases}$$
//! and, from $\partial_{\dot q_j} v_i = S_j$, $\partial_{\dot q_j} a_i = 2\dot S_j + S_j\times v_i$,
//! $$\frac{\partial\tau_k}{\partial\dot q_j} = S_k^\top\big(2 I^c_m\dot S_j + (B^c_m - Y^c_m) S_j\big),
//!   \qquad m = \max(k, j).$$
//! Per joint pair that is three dot products of 6-vectors: $O(N^2)$ with a small constant,
//! where differentiating the RNEA by dual numbers takes $2N$ passes of $O(N)$.
//!
//! # Derivatives of the specific force
//! The tool point $x$ (world) is fixed in link $N$; with $v_N = (\omega; u)$,
//! $a_N = (\dot\omega; \alpha)$ (gravity included), $\dot x = u + \omega\times x$ and the
//! specific force $\phi = \alpha + \dot\omega\times x + \omega\times\dot x$ in world axes,
//! $f_t = R_{wt}^\top\phi$. A change $(\delta v, \delta a, \delta x)$ changes $\phi$ by
//! $\delta\phi = \delta\alpha + \delta\dot\omega\times x + \dot\omega\times\delta x +
//! \delta\omega\times\dot x + \omega\times(\delta u + \delta\omega\times x + \omega\times\delta x)$;
//! $q_j$ gives the $\delta v, \delta a$ above with $\delta x = z_j\times(x - o_j)$ and turns
//! the tool frame, $\partial_{q_j} f_t = R_{wt}^\top(\delta\phi - z_j\times\phi)$;
//! $\dot q_j$ gives $\delta v = S_j$, $\delta a = 2\dot S_j + S_j\times v_N$, $\delta x = 0$;
//! $\partial f_t/\partial\ddot q_j = R_{wt}^\top z_j\times(x - o_j)$.

use super::chain::SerialChain;
use super::SpecificForceDerivatives;
use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};

/// Per-link world-frame quantities of one configuration and motion (sized once by
/// [`WorldPass::new`]).
#[derive(Clone, Debug)]
pub(crate) struct WorldPass {
    /// $R_{wi}$ and $o_i$: world rotation and origin of link frame $i$.
    pub(crate) rot: Vec<Matrix3<f64>>,
    pub(crate) pos: Vec<Vector3<f64>>,
    /// $S_i$, $\dot S_i$, $v_i$, $a_i$ (gravity included).
    s: Vec<Vector6<f64>>,
    sd: Vec<Vector6<f64>>,
    v: Vec<Vector6<f64>>,
    a: Vec<Vector6<f64>>,
    /// $I_i$ about the world origin.
    inertia: Vec<Inertia>,
    /// $F_i$.
    force: Vec<Vector6<f64>>,
    /// $I^c_i$, $B^c_i$, $Y^c_i$.
    ic: Vec<Inertia>,
    bc: Vec<Matrix6<f64>>,
    yc: Vec<Matrix6<f64>>,
    /// $I^c_k S_k$, $B^{c\top}_k S_k$, $Y^{c\top}_k S_k$.
    alpha: Vec<Vector6<f64>>,
    beta: Vec<Vector6<f64>>,
    gamma: Vec<Vector6<f64>>,
    /// The $(q, \dot q)$ of the pass, for the debug check of the `_after_` evaluations.
    q: Vec<f64>,
    qd: Vec<f64>,
    /// Whether $a_i$ include $\ddot q$ (else the pass is at $\ddot q = 0$).
    with_qdd: bool,
    /// Whether `q` and the poses are of a pass made ([`SerialChain::world_kinematics`]),
    /// not the zeros and identities of [`WorldPass::new`].
    made: bool,
}

impl WorldPass {
    pub(crate) fn new(n: usize) -> Self {
        let z6 = Vector6::zeros();
        let m6 = Matrix6::zeros();
        Self {
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
            s: vec![z6; n],
            sd: vec![z6; n],
            v: vec![z6; n],
            a: vec![z6; n],
            inertia: vec![Inertia::ZERO; n],
            force: vec![z6; n],
            ic: vec![Inertia::ZERO; n],
            bc: vec![m6; n],
            yc: vec![m6; n],
            alpha: vec![z6; n],
            beta: vec![z6; n],
            gamma: vec![z6; n],
            q: vec![0.0; n],
            qd: vec![0.0; n],
            with_qdd: false,
            made: false,
        }
    }

    /// The configuration part of `other` (what [`SerialChain::world_kinematics`] writes:
    /// poses, screws, inertias and $q$), so that this pass is as if made at its $q$.
    pub(crate) fn copy_kinematics_from(&mut self, other: &WorldPass) {
        self.rot.copy_from_slice(&other.rot);
        self.pos.copy_from_slice(&other.pos);
        self.s.copy_from_slice(&other.s);
        self.inertia.copy_from_slice(&other.inertia);
        self.q.copy_from_slice(&other.q);
        self.made = other.made;
    }

    /// The motion part of `other` that [`SerialChain::world_dynamics`] at $\ddot q = 0$
    /// writes ($\dot S_i$, $v_i$, $a_i$, $F_i$, $\dot q$): with the kinematics of the same
    /// $q$, this pass is then as if made at `other`'s $(q, \dot q)$.
    pub(crate) fn copy_motion_from(&mut self, other: &WorldPass) {
        let motion = [
            (&mut self.sd, &other.sd),
            (&mut self.v, &other.v),
            (&mut self.a, &other.a),
            (&mut self.force, &other.force),
        ];
        for (to, from) in motion {
            to.copy_from_slice(from);
        }
        self.qd.copy_from_slice(&other.qd);
        self.with_qdd = other.with_qdd;
    }

    /// Whether this pass has the poses that `other` has (both made at the same $q$).
    pub(crate) fn has_poses_of(&self, other: &WorldPass) -> bool {
        other.made && self.has_poses_at(&other.q)
    }

    /// Whether the poses of this pass are those at `q` ([`super::same_bits`]).
    pub(crate) fn has_poses_at(&self, q: &[f64]) -> bool {
        self.made && super::same_bits(&self.q, q)
    }

    /// $R_{wi}$ and the world axis $z_i$ of joint $i$ (the angular part of $S_i$).
    pub(crate) fn rotation_and_axis(&self, i: usize) -> (&Matrix3<f64>, Vector3<f64>) {
        (&self.rot[i], ang(&self.s[i]))
    }

    /// Whether the pass was made at $(q, \dot q)$.
    pub(crate) fn is_at(&self, q: &[f64], qd: &[f64]) -> bool {
        self.q == q && self.qd == qd
    }

    /// Whether the accelerations include $\ddot q$.
    pub(crate) fn has_acceleration(&self) -> bool {
        self.with_qdd
    }
}

#[inline(always)]
fn ang(m: &Vector6<f64>) -> Vector3<f64> {
    m.fixed_rows::<3>(0).into_owned()
}

#[inline(always)]
fn lin(m: &Vector6<f64>) -> Vector3<f64> {
    m.fixed_rows::<3>(3).into_owned()
}

#[inline(always)]
fn join(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// $m\times m'$ of motion vectors.
#[inline(always)]
fn cross_motion(m: &Vector6<f64>, n: &Vector6<f64>) -> Vector6<f64> {
    let (w, v, nw, nv) = (ang(m), lin(m), ang(n), lin(n));
    join(w.cross(&nw), w.cross(&nv) + v.cross(&nw))
}

/// $m\times^* f$, a motion vector times a force vector.
#[inline(always)]
fn cross_force(m: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, v, n, fl) = (ang(m), lin(m), ang(f), lin(f));
    join(w.cross(&n) + v.cross(&fl), w.cross(&fl))
}

/// The 6 × 6 matrix of $m\times$ (the dense reference of the block formulas).
#[cfg(test)]
fn cross_motion_matrix(m: &Vector6<f64>) -> Matrix6<f64> {
    let (w, v) = (ang(m).cross_matrix(), lin(m).cross_matrix());
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&v);
    x
}

/// The 6 × 6 matrix of $m \mapsto m\times^* h$ for a force vector $h = (n; f)$:
/// $\begin{pmatrix}-[n]_\times & -[f]_\times\\ -[f]_\times & 0\end{pmatrix}$ (the dense
/// reference of the block formulas).
#[cfg(test)]
fn force_bar_matrix(h: &Vector6<f64>) -> Matrix6<f64> {
    let (n, f) = (-ang(h).cross_matrix(), -lin(h).cross_matrix());
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&n);
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&f);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&f);
    x
}

/// $R I R^\top$ of a symmetric $I$ (a chain's link inertias are, validated to 1e-9):
/// $T = RI$, then the lower triangle of $TR^\top$ mirrored (45 products where the two
/// full products take 54). The lower triangle has the bits of the full product; the
/// upper one is now its mirror, where the full product rounded it on its own, so the
/// result is exactly symmetric and what follows from it changes at rounding level.
#[inline(always)]
fn rotate_symmetric(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    let t = r * i;
    let mut out = Matrix3::zeros();
    for a in 0..3 {
        for b in 0..=a {
            let v = t[(a, 0)] * r[(b, 0)] + t[(a, 1)] * r[(b, 1)] + t[(a, 2)] * r[(b, 2)];
            out[(a, b)] = v;
            out[(b, a)] = v;
        }
    }
    out
}

/// A spatial inertia about the world origin in 10 numbers: mass $m$, first moment
/// $h = mc$ ($c$ the centre of mass) and the rotational inertia about the origin
/// $\bar I = I_c + m(|c|^2E - cc^\top)$; as a matrix
/// $\begin{pmatrix}\bar I & [h]_\times\\ -[h]_\times & mE\end{pmatrix}$.
/// Its product with a motion vector and the composite sums cost a third of the 6 × 6's.
#[derive(Clone, Copy, Debug)]
struct Inertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Inertia {
    const ZERO: Self = Self {
        m: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Mass `m` at the centre of mass `c` (world) with rotational inertia `ic` about it
    /// (world axes).
    #[inline]
    fn new(m: f64, c: &Vector3<f64>, ic: &Matrix3<f64>) -> Self {
        let i = ic + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        Self { m, h: c * m, i }
    }

    /// $I(\omega; u) = (\bar I\omega + h\times u;\ mu - h\times\omega)$.
    #[inline(always)]
    fn mul(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let (w, u) = (ang(v), lin(v));
        join(self.i * w + self.h.cross(&u), u * self.m - self.h.cross(&w))
    }

    #[inline(always)]
    fn add(&mut self, o: &Self) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }

    /// Add $Y = I(v\times)$ to `y` and $B = \bar H(Iv) - (v\times)^\top I$ to `b` (the
    /// terms of the derivatives in the module docs), by 3 × 3 blocks: with
    /// $W = [\omega]_\times$, $U = [u]_\times$, $H = [h]_\times$ and $Iv = (n; f)$,
    /// $$Y = \begin{pmatrix}\bar IW + HU & HW\\ -HW + mU & mW\end{pmatrix},\quad
    ///   B = \begin{pmatrix}-[n]_\times - (\bar IW)^\top - UH & -[f]_\times + WH + mU\\
    ///   -[f]_\times - WH & mW\end{pmatrix},$$
    /// where a product of two cross-product matrices is $[a]_\times[b]_\times = ba^\top - (a\cdot b)E$.
    #[inline]
    fn add_derivative_terms(&self, v: &Vector6<f64>, y: &mut Matrix6<f64>, b: &mut Matrix6<f64>) {
        let (omega, u) = (ang(v), lin(v));
        let skew_product = |a: &Vector3<f64>, c: &Vector3<f64>| -> Matrix3<f64> {
            c * a.transpose() - Matrix3::identity() * a.dot(c)
        };
        let (w, ux) = (omega.cross_matrix(), u.cross_matrix());
        let iw = self.i * w;
        let (hu, hw) = (skew_product(&self.h, &u), skew_product(&self.h, &omega));
        let (uh, wh) = (skew_product(&u, &self.h), skew_product(&omega, &self.h));
        let iv = self.mul(v);
        let (nx, fx) = (ang(&iv).cross_matrix(), lin(&iv).cross_matrix());
        let mw = w * self.m;
        let add = |m: &mut Matrix6<f64>, r: usize, c: usize, blk: Matrix3<f64>| {
            let mut view = m.fixed_view_mut::<3, 3>(r, c);
            view += blk;
        };
        add(y, 0, 0, iw + hu);
        add(y, 0, 3, hw);
        add(y, 3, 0, ux * self.m - hw);
        add(y, 3, 3, mw);
        add(b, 0, 0, -nx - iw.transpose() - uh);
        add(b, 0, 3, -fx + wh + ux * self.m);
        add(b, 3, 0, -fx - wh);
        add(b, 3, 3, mw);
    }

    /// The 6 × 6 matrix (the dense reference of the tests).
    #[cfg(test)]
    fn matrix(&self) -> Matrix6<f64> {
        let hx = self.h.cross_matrix();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.i);
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-hx));
        x.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.m));
        x
    }
}

impl SerialChain {
    /// World poses $R_{wi}, o_i$, joint screws $S_i$ and spatial inertias $I_i$ at `q`.
    pub(crate) fn world_kinematics(&self, w: &mut WorldPass, q: &[f64]) {
        w.q.copy_from_slice(q);
        w.made = true;
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for (i, (j, l)) in self.joints().iter().zip(self.links()).enumerate() {
            p += r * j.origin_translation;
            r = self.link_rotation(i, &r, q[i]);
            w.rot[i] = r;
            w.pos[i] = p;
            let z = self.world_axis(i, &r);
            w.s[i] = join(z, p.cross(&z));
            let c = p + r * l.com;
            w.inertia[i] = Inertia::new(l.mass, &c, &rotate_symmetric(&r, &l.inertia));
        }
    }

    /// After [`Self::world_kinematics`]: $\dot S_i$, $v_i$, $a_i$ (with gravity), the
    /// composite forces $F_i$ and the torques $\tau_i = S_i\cdot F_i$ into `tau`; $\ddot q$ =
    /// `qdd`, or 0 if `None`.
    pub(crate) fn world_dynamics(
        &self, w: &mut WorldPass, qd: &[f64], qdd: Option<&[f64]>, tau: &mut [f64],
    ) {
        let n = self.dof();
        w.qd.copy_from_slice(qd);
        w.with_qdd = qdd.is_some();
        let (mut v, mut a) = (Vector6::zeros(), self.base_acceleration());
        for i in 0..n {
            let s = w.s[i];
            let sd = cross_motion(&v, &s);
            v += s * qd[i];
            a += sd * qd[i];
            if let Some(qdd) = qdd {
                a += s * qdd[i];
            }
            w.sd[i] = sd;
            w.v[i] = v;
            w.a[i] = a;
        }
        self.world_forces(w, tau);
    }

    /// After [`Self::world_dynamics`] at $\ddot q = 0$: the accelerations of the same pass
    /// at $\ddot q$ = `qdd`, adding $\sum_{k\le i} S_k\ddot q_k$ to each $a_i$ (the forces
    /// are left for [`Self::world_forces`], which the specific force does not need).
    pub(crate) fn world_add_acceleration(&self, w: &mut WorldPass, qdd: &[f64]) {
        debug_assert!(!w.with_qdd, "the pass already has its q̈");
        w.with_qdd = true;
        let mut da = Vector6::zeros();
        for (i, &qdd_i) in qdd.iter().enumerate() {
            da += w.s[i] * qdd_i;
            w.a[i] += da;
        }
    }

    /// $F_i$ and $\tau_i$ from $I_i$, $v_i$, $a_i$.
    pub(crate) fn world_forces(&self, w: &mut WorldPass, tau: &mut [f64]) {
        let mut total = Vector6::zeros();
        for i in (0..self.dof()).rev() {
            let inertia = &w.inertia[i];
            total += inertia.mul(&w.a[i]) + cross_force(&w.v[i], &inertia.mul(&w.v[i]));
            w.force[i] = total;
            tau[i] = w.s[i].dot(&total);
        }
    }

    /// $(v_p, a_p)$ of joint `j`'s parent link $p = j - 1$ ($v_0 = 0$, $a_0$ the base
    /// acceleration, for the first joint).
    #[inline]
    fn parent_motion(&self, w: &WorldPass, j: usize) -> (Vector6<f64>, Vector6<f64>) {
        if j == 0 {
            (Vector6::zeros(), self.base_acceleration())
        } else {
            (w.v[j - 1], w.a[j - 1])
        }
    }

    /// $a_0 = (0;\ -g_w)$, $g_w = (0, 0, -g)$.
    fn base_acceleration(&self) -> Vector6<f64> {
        Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, self.gravity())
    }

    /// $M_{kj} = S_k^\top I^c_{\max(k,j)} S_j$ into `m` after [`Self::world_kinematics`].
    pub(crate) fn world_mass_matrix(&self, w: &mut WorldPass, m: &mut DMatrix<f64>) {
        let n = self.dof();
        assert_eq!(m.shape(), (n, n), "the mass matrix is N × N");
        let m = &mut m.as_mut_slice()[..n * n];
        let mut ic = Inertia::ZERO;
        for j in (0..n).rev() {
            ic.add(&w.inertia[j]);
            let f = ic.mul(&w.s[j]);
            for (k, sk) in w.s[..=j].iter().enumerate() {
                let v = sk.dot(&f);
                m[j * n + k] = v;
                m[k * n + j] = v;
            }
        }
    }

    /// $\partial\tau/\partial q$ and $\partial\tau/\partial\dot q$ into `dq`, `dqd` (N × N) at
    /// $(q, \dot q, \ddot q)$ by the analytic formulas of the module docs, after
    /// [`Self::world_kinematics`] at $q$ and [`Self::world_dynamics`] at $(\dot q, \ddot q)$.
    pub(crate) fn world_dynamics_derivatives(
        &self, w: &mut WorldPass, dq: &mut DMatrix<f64>, dqd: &mut DMatrix<f64>,
    ) {
        let n = self.dof();
        // composites I^c, B^c, Y^c
        let (mut ic, mut bc, mut yc) = (Inertia::ZERO, Matrix6::zeros(), Matrix6::zeros());
        for i in (0..n).rev() {
            let inertia = &w.inertia[i];
            inertia.add_derivative_terms(&w.v[i], &mut yc, &mut bc);
            ic.add(inertia);
            w.ic[i] = ic;
            w.bc[i] = bc;
            w.yc[i] = yc;
            let s = &w.s[i];
            w.alpha[i] = ic.mul(s);
            w.beta[i] = bc.tr_mul(s);
            w.gamma[i] = yc.tr_mul(s);
        }
        let (dq_all, dqd_all) = (dq.as_mut_slice(), dqd.as_mut_slice());
        for j in 0..n {
            let (vp, ap) = self.parent_motion(w, j);
            let (s, sd) = (w.s[j], w.sd[j]);
            let c1 = sd;
            let c3 = -cross_motion(&s, &vp);
            let c2 = -(cross_motion(&sd, &vp) + cross_motion(&s, &ap));
            // k < j: the whole change of F_j, projected on S_k
            let g = cross_force(&s, &w.force[j]) + w.ic[j].mul(&c2) + w.bc[j] * c3 - w.yc[j] * c1;
            let h = w.ic[j].mul(&sd) * 2.0 + (w.bc[j] - w.yc[j]) * s;
            // column j of both (column-major), walked with the per-joint vectors
            let (dq_j, dqd_j) = (
                &mut dq_all[j * n..(j + 1) * n],
                &mut dqd_all[j * n..(j + 1) * n],
            );
            for ((x, y), sk) in dq_j.iter_mut().zip(dqd_j.iter_mut()).zip(&w.s).take(j) {
                *x = sk.dot(&g);
                *y = sk.dot(&h);
            }
            // k ≥ j: the change of F_k without its rigid part
            let per_k = w.alpha.iter().zip(&w.beta).zip(&w.gamma).skip(j);
            for ((x, y), ((alpha, beta), gamma)) in
                dq_j[j..].iter_mut().zip(dqd_j[j..].iter_mut()).zip(per_k)
            {
                *x = alpha.dot(&c2) + beta.dot(&c3) - gamma.dot(&c1);
                *y = 2.0 * alpha.dot(&sd) + (beta - gamma).dot(&s);
            }
        }
    }

    /// The specific force at the tool point `r` (tool frame) in tool axes into `f`, and
    /// with `derivs` its derivatives (module docs), after [`Self::world_kinematics`] and
    /// [`Self::world_dynamics`] at $(q, \dot q, \ddot q)$.
    pub(crate) fn world_specific_force(
        &self, w: &WorldPass, r: &Vector3<f64>, f: &mut Vector3<f64>,
        derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        let n = self.dof();
        let last = n - 1;
        let (rn, on) = (w.rot[last], w.pos[last]);
        let x = on + rn * (self.tool_translation() + self.tool_rotation() * r);
        let r_tw = (rn * self.tool_rotation()).transpose();
        let (vn, an) = (w.v[last], w.a[last]);
        let (omega, u, omega_d, alpha) = (ang(&vn), lin(&vn), ang(&an), lin(&an));
        let xd = u + omega.cross(&x);
        let phi = alpha + omega_d.cross(&x) + omega.cross(&xd);
        *f = r_tw * phi;
        let Some(derivs) = derivs else { return };
        // δφ for a change (δv, δa, δx) of link N's motion and the point
        let dphi = |dv: &Vector6<f64>, da: &Vector6<f64>, dx: &Vector3<f64>| {
            let (dw, du, dwd, dal) = (ang(dv), lin(dv), ang(da), lin(da));
            let dxd = du + dw.cross(&x) + omega.cross(dx);
            dal + dwd.cross(&x) + omega_d.cross(dx) + dw.cross(&xd) + omega.cross(&dxd)
        };
        for j in 0..n {
            let (vp, ap) = self.parent_motion(w, j);
            let (s, sd) = (w.s[j], w.sd[j]);
            let z = ang(&s);
            let lever = z.cross(&(x - w.pos[j]));
            let dv = cross_motion(&s, &(vn - vp));
            let da = cross_motion(&sd, &(vn - vp)) + cross_motion(&s, &(an - ap));
            let dq = r_tw * (dphi(&dv, &da, &lever) - z.cross(&phi));
            derivs.dq.set_column(j, &dq);
            let da = sd * 2.0 + cross_motion(&s, &vn);
            derivs
                .dqd
                .set_column(j, &(r_tw * dphi(&s, &da, &Vector3::zeros())));
            derivs.dqdd.set_column(j, &(r_tw * lever));
        }
    }
}

#[cfg(test)]
mod tests {
    //! The world-frame algorithms against the link-frame RNEA they replace on the hot
    //! path: the mass matrix against N RNEA columns, and the analytic derivatives against
    //! dual-number differentiation of the RNEA (an independent route to the same exact
    //! derivatives), on the six-axis default and on the two-axis robot as a chain.
    use super::super::{Arm, ChainData, SpecificForceDerivatives};
    use crate::Robot;
    use nalgebra::{DMatrix, Matrix3xX, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn chains() -> Vec<super::SerialChain> {
        [Robot::six_axis(), Robot::two_axis_from_urdf().unwrap()]
            .into_iter()
            .map(|r| match r.arm() {
                Arm::Chain(c) => c.clone(),
                Arm::TwoAxis(_) => panic!("a URDF robot has a chain arm"),
            })
            .collect()
    }

    fn random(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| rng.random_range(-scale..scale)).collect()
    }

    fn assert_close(what: &str, a: &[f64], b: &[f64]) {
        let scale = b.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-10 * scale,
                "{what}[{i}]: {x} (world frame) vs {y} (RNEA), scale {scale}"
            );
        }
    }

    #[test]
    fn block_derivative_terms_equal_their_dense_6x6_definitions() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for _ in 0..20 {
            let r = |rng: &mut ChaCha8Rng| {
                Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            };
            let (c, a) = (r(&mut rng), r(&mut rng));
            let ic =
                nalgebra::Matrix3::from_diagonal(&Vector3::new(2.0, 3.0, 4.0)) + a * a.transpose();
            let inertia = super::Inertia::new(rng.random_range(1.0..50.0), &c, &ic);
            let v = nalgebra::Vector6::from_fn(|_, _| rng.random_range(-2.0..2.0));
            let (mut y, mut b) = (nalgebra::Matrix6::zeros(), nalgebra::Matrix6::zeros());
            inertia.add_derivative_terms(&v, &mut y, &mut b);
            let (im, crm) = (inertia.matrix(), super::cross_motion_matrix(&v));
            let y_ref = im * crm;
            // B m = m ×* (I v) + v ×* (I m), v ×* = −(v ×)ᵀ
            let b_ref = super::force_bar_matrix(&(im * v)) - crm.transpose() * im;
            assert_close("Y = I (v×)", y.as_slice(), y_ref.as_slice());
            assert_close("B", b.as_slice(), b_ref.as_slice());
            // and B is what it claims: m ↦ m ×* (I v) + v ×* (I m)
            let m = nalgebra::Vector6::from_fn(|i, _| 0.3 * i as f64 - 0.7);
            let bm = super::cross_force(&m, &(im * v)) + super::cross_force(&v, &(im * m));
            assert_close("B m", (b * m).as_slice(), bm.as_slice());
        }
    }

    /// `check(chain, data, q, q̇, q̈)` at 20 random motions of each chain.
    fn at_random_motions(
        seed: u64,
        mut check: impl FnMut(&super::SerialChain, &mut ChainData, &[f64], &[f64], &[f64]),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for chain in chains() {
            let n = chain.dof();
            let mut d = chain.new_data();
            for _ in 0..20 {
                let q = random(&mut rng, n, 3.0);
                let (qd, qdd) = (random(&mut rng, n, 2.0), random(&mut rng, n, 5.0));
                check(&chain, &mut d, &q, &qd, &qdd);
            }
        }
    }

    #[test]
    fn joint_axes_after_the_dynamics_equal_a_pass_of_their_own() {
        // the gyro reads the world pass the dynamics made at q; at another q it makes
        // its own poses
        at_random_motions(19, |chain, d, q, qd, _| {
            let n = chain.dof();
            let (mut m, mut tau) = (DMatrix::zeros(n, n), vec![0.0; n]);
            let (mut axes, mut axes_ref) = (Matrix3xX::zeros(n), Matrix3xX::zeros(n));
            let r_ref = chain.joint_axes(&mut chain.new_data(), q, &mut axes_ref);
            chain.mass_matrix_and_bias(d, q, qd, &mut m, &mut tau);
            let r = chain.joint_axes_after_dynamics(d, q, &mut axes);
            assert_eq!(r, r_ref);
            assert_eq!(axes, axes_ref);
            let other: Vec<f64> = q.iter().map(|v| v + 0.25).collect();
            let r_other = chain.joint_axes_after_dynamics(d, &other, &mut axes);
            let r_other_ref = chain.joint_axes(&mut chain.new_data(), &other, &mut axes_ref);
            assert_eq!(r_other, r_other_ref);
            assert_eq!(axes, axes_ref);
        });
    }

    #[test]
    fn composite_rigid_body_mass_matrix_equals_rnea_columns() {
        at_random_motions(11, |chain, d, q, _, _| {
            let n = chain.dof();
            let (mut m, mut m_ref) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            chain.mass_matrix(d, q, &mut m);
            chain.mass_matrix_by_rnea(d, q, &mut m_ref);
            assert_close("M", m.as_slice(), m_ref.as_slice());
        });
    }

    #[test]
    fn world_frame_bias_torque_equals_the_rnea() {
        at_random_motions(12, |chain, d, q, qd, _| {
            let n = chain.dof();
            let (mut m, mut tau, mut tau_ref) = (DMatrix::zeros(n, n), vec![0.0; n], vec![0.0; n]);
            chain.mass_matrix_and_bias(d, q, qd, &mut m, &mut tau);
            chain.inverse_dynamics(d, q, qd, &vec![0.0; n], &mut tau_ref);
            assert_close("C q̇ + G", &tau, &tau_ref);
        });
    }

    #[test]
    fn analytic_inverse_dynamics_derivatives_equal_dual_numbers() {
        at_random_motions(13, |chain, d, q, qd, qdd| {
            let n = chain.dof();
            let z = || DMatrix::<f64>::zeros(n, n);
            let (mut dq, mut dqd, mut dq_ref, mut dqd_ref) = (z(), z(), z(), z());
            chain.inverse_dynamics_derivatives(d, q, qd, qdd, &mut dq, &mut dqd);
            chain.inverse_dynamics_derivatives_by_dual_numbers(
                d,
                q,
                qd,
                qdd,
                &mut dq_ref,
                &mut dqd_ref,
            );
            assert_close("∂τ/∂q", dq.as_slice(), dq_ref.as_slice());
            assert_close("∂τ/∂q̇", dqd.as_slice(), dqd_ref.as_slice());
        });
    }

    #[test]
    fn analytic_specific_force_derivatives_equal_dual_numbers() {
        at_random_motions(14, |chain, d, q, qd, qdd| {
            let n = chain.dof();
            let z = || Matrix3xX::<f64>::zeros(n);
            let (mut a, mut b, mut c) = (z(), z(), z());
            let (mut a_ref, mut b_ref, mut c_ref) = (z(), z(), z());
            let r = Vector3::new(0.05, -0.03, 0.12);
            let (mut f, mut f_ref, mut f_plain) =
                (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
            let derivs = |dq, dqd, dqdd| Some(SpecificForceDerivatives { dq, dqd, dqdd });
            chain.specific_force(d, q, qd, qdd, &r, &mut f, derivs(&mut a, &mut b, &mut c));
            chain.specific_force_by_dual_numbers(
                d,
                q,
                qd,
                qdd,
                &r,
                &mut f_ref,
                derivs(&mut a_ref, &mut b_ref, &mut c_ref),
            );
            chain.specific_force(d, q, qd, qdd, &r, &mut f_plain, None);
            assert_close("f_t", f.as_slice(), f_ref.as_slice());
            assert_close(
                "f_t without derivatives",
                f_plain.as_slice(),
                f_ref.as_slice(),
            );
            assert_close("∂f_t/∂q", a.as_slice(), a_ref.as_slice());
            assert_close("∂f_t/∂q̇", b.as_slice(), b_ref.as_slice());
            assert_close("∂f_t/∂q̈", c.as_slice(), c_ref.as_slice());
        });
    }
}
