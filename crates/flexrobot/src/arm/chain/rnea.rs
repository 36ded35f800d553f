//! The recursive Newton–Euler kernels of [`SerialChain`] (see the parent module's docs):
//! one pass over the links on `f64` or on dual numbers, outward for the velocities and
//! accelerations, inward for the forces and the joint torques.

use super::SerialChain;
use nalgebra::{Matrix3, RealField, Vector3};
#[cfg(test)]
use num_dual::Dual64;

/// The scalars the RNEA runs on: `f64`, and [`num_dual::Dual64`] for exact derivatives.
pub(in crate::arm) trait Scalar: RealField + Copy + From<f64> {}
impl<T: RealField + Copy + From<f64>> Scalar for T {}

#[inline]
pub(super) fn lift<T: Scalar>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::from)
}

#[inline]
pub(super) fn lift_m<T: Scalar>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(T::from)
}

/// $\mathrm{Rot}(a,\theta) = \cos\theta\,E + \sin\theta\,[a]_\times + (1-\cos\theta)\,a a^\top$
/// (exact for the principal axes, so a planar chain reproduces the closed form).
#[inline]
pub(in crate::arm) fn axis_rotation<T: Scalar>(a: &Vector3<f64>, theta: T) -> Matrix3<T> {
    let (s, c) = theta.sin_cos();
    axis_rotation_sc(a, s, c)
}

/// [`axis_rotation`] from $\sin\theta$ and $\cos\theta$.
#[inline]
pub(in crate::arm) fn axis_rotation_sc<T: Scalar>(a: &Vector3<f64>, s: T, c: T) -> Matrix3<T> {
    let v = T::one() - c;
    let (x, y, z) = (T::from(a.x), T::from(a.y), T::from(a.z));
    Matrix3::new(
        c + v * x * x,
        v * x * y - s * z,
        v * x * z + s * y,
        v * x * y + s * z,
        c + v * y * y,
        v * y * z - s * x,
        v * x * z - s * y,
        v * y * z + s * x,
        c + v * z * z,
    )
}

/// The per-link quantities of one RNEA pass over the scalar `T` (`f64` or a dual number).
#[derive(Clone, Debug)]
pub(super) struct Pass<T: nalgebra::Scalar> {
    pub(super) q: Vec<T>,
    pub(super) qd: Vec<T>,
    pub(super) qdd: Vec<T>,
    pub(super) tau: Vec<T>,
    /// ${}^{i-1}R_i(q_i)$.
    pub(super) rot: Vec<Matrix3<T>>,
    /// $\omega_i$, $\dot\omega_i$, $\alpha_i$ (origin acceleration minus gravity), frame $i$.
    pub(super) w: Vec<Vector3<T>>,
    pub(super) wd: Vec<Vector3<T>>,
    pub(super) acc: Vec<Vector3<T>>,
    /// Force and moment that link $i-1$ exerts on link $i$, frame $i$.
    pub(super) f: Vec<Vector3<T>>,
    pub(super) n: Vec<Vector3<T>>,
}

impl<T: Scalar> Pass<T> {
    pub(super) fn new(n: usize) -> Self {
        let z = Vector3::zeros();
        Self {
            q: vec![T::zero(); n],
            qd: vec![T::zero(); n],
            qdd: vec![T::zero(); n],
            tau: vec![T::zero(); n],
            rot: vec![Matrix3::identity(); n],
            w: vec![z; n],
            wd: vec![z; n],
            acc: vec![z; n],
            f: vec![z; n],
            n: vec![z; n],
        }
    }
}

impl SerialChain {
    /// ${}^{i-1}R_i(q_i)$ for all links, from `s.q`.
    pub(super) fn rotations<T: Scalar>(&self, s: &mut Pass<T>) {
        for (i, j) in self.joints.iter().enumerate() {
            s.rot[i] = lift_m::<T>(&j.origin_rotation) * axis_rotation(&j.axis, s.q[i]);
        }
    }

    /// The outward pass from `s.rot`, `s.qd`, `s.qdd` with base acceleration `acc0`
    /// ($-g_w$, or 0 without gravity).
    pub(super) fn outward<T: Scalar>(&self, s: &mut Pass<T>, acc0: Vector3<T>) {
        let (mut w, mut wd, mut acc) = (Vector3::<T>::zeros(), Vector3::<T>::zeros(), acc0);
        for (i, j) in self.joints.iter().enumerate() {
            let rt = s.rot[i].transpose();
            let p = lift::<T>(&j.origin_translation);
            let a = lift::<T>(&j.axis);
            acc = rt * (acc + wd.cross(&p) + w.cross(&w.cross(&p)));
            let w_in = rt * w;
            w = w_in + a * s.qd[i];
            wd = rt * wd + a * s.qdd[i] + w_in.cross(&a) * s.qd[i];
            s.w[i] = w;
            s.wd[i] = wd;
            s.acc[i] = acc;
        }
    }

    /// The inward pass after [`Self::outward`]: joint torques into `s.tau`.
    pub(super) fn inward<T: Scalar>(&self, s: &mut Pass<T>) {
        let n = self.dof();
        for i in (0..n).rev() {
            let l = &self.links[i];
            let (m, c, inertia) = (T::from(l.mass), lift::<T>(&l.com), lift_m::<T>(&l.inertia));
            let (w, wd) = (s.w[i], s.wd[i]);
            let force = (s.acc[i] + wd.cross(&c) + w.cross(&w.cross(&c))) * m;
            let mut f = force;
            let mut moment = inertia * wd + w.cross(&(inertia * w)) + c.cross(&force);
            if i + 1 < n {
                let r = s.rot[i + 1];
                let f_child = r * s.f[i + 1];
                f += f_child;
                moment += r * s.n[i + 1]
                    + lift::<T>(&self.joints[i + 1].origin_translation).cross(&f_child);
            }
            s.f[i] = f;
            s.n[i] = moment;
            s.tau[i] = lift::<T>(&self.joints[i].axis).dot(&moment);
        }
    }

    /// $-g_w = (0, 0, g)$ or zero.
    pub(super) fn base_acc<T: Scalar>(&self, gravity: bool) -> Vector3<T> {
        Vector3::new(
            T::zero(),
            T::zero(),
            T::from(if gravity { self.gravity } else { 0.0 }),
        )
    }

    /// Column `j` of $M$ into `s.tau`, after [`Self::rotations`].
    pub(super) fn mass_column<T: Scalar>(&self, s: &mut Pass<T>, j: usize) {
        s.qd.fill(T::zero());
        s.qdd.fill(T::zero());
        s.qdd[j] = T::one();
        self.outward(s, Vector3::zeros());
        self.inward(s);
    }

    /// Acceleration minus gravity (if `acc0` held it) of the point `r` of the tool frame,
    /// in link-$N$ axes, after [`Self::outward`].
    pub(super) fn point_acc<T: Scalar>(&self, s: &Pass<T>, r: &Vector3<f64>) -> Vector3<T> {
        let n = self.dof() - 1;
        let x = lift::<T>(&(self.tool_translation + self.tool_rotation * r));
        let (w, wd) = (s.w[n], s.wd[n]);
        s.acc[n] + wd.cross(&x) + w.cross(&w.cross(&x))
    }

    /// The rotations and the outward pass with gravity at $(q, \dot q, \ddot q)$, loaded
    /// into `s`.
    #[inline]
    pub(super) fn outward_at(&self, s: &mut Pass<f64>, q: &[f64], qd: &[f64], qdd: &[f64]) {
        s.q.copy_from_slice(q);
        s.qd.copy_from_slice(qd);
        s.qdd.copy_from_slice(qdd);
        self.rotations(s);
        self.outward(s, self.base_acc(true));
    }

    /// Load real values into the dual pass, all derivative parts zero.
    #[cfg(test)]
    pub(super) fn load_dual(s: &mut Pass<Dual64>, q: &[f64], qd: &[f64], qdd: &[f64]) {
        for i in 0..q.len() {
            s.q[i] = Dual64::from_re(q[i]);
            s.qd[i] = Dual64::from_re(qd[i]);
            s.qdd[i] = Dual64::from_re(qdd[i]);
        }
    }
}
