//! The model traits every estimator works with (mherb/kalman, filterpy): a discrete
//! system and a measurement, kept apart from the filters.
//!
//! Vectors are slices, matrices `nalgebra::DMatrix<f64>` (column-major) sized by the
//! caller; implementations write into them and allocate nothing.
//!
//! A model may name its entries ([`SystemModel::state_name`],
//! [`MeasurementModel::measurement_name`], …) so that a filter's errors say which
//! component failed ("x̂ after the prediction is not finite: q̇a of joint 1 (entry 12) is
//! NaN"); the defaults are neutral (`x[12]`).

use crate::check::check_shape;
use crate::error::Result;
use nalgebra::DMatrix;

/// A discrete system $x_{k+1} = F(x_k, u_k, w_k)$, the paper's (3.3a)/(4.2).
///
/// `w` are the process-noise inputs of length [`SystemModel::nw`] (0 if the model has
/// none, e.g. purely additive noise); `w = None` means $w = 0$.
pub trait SystemModel {
    /// Workspace of one evaluation thread.
    type Data;
    /// A fresh workspace.
    fn new_data(&self) -> Self::Data;
    /// State length $n_x$.
    fn nx(&self) -> usize;
    /// Input length $n_u$.
    fn nu(&self) -> usize;
    /// Noise-input length $n_w$ (default 0: a model whose noise is additive only).
    fn nw(&self) -> usize {
        0
    }
    /// What state entry `i` is, for error messages (default `x[i]`).
    fn state_name(&self, i: usize) -> String {
        format!("x[{i}]")
    }
    /// The largest magnitude state entry `i` can physically have, in its units (default
    /// unbounded): a prior mean beyond it, or a prior standard deviation beyond it, is
    /// an input error, refused by [`crate::Estimator::prior`] before any step.
    fn state_limit(&self, _i: usize) -> f64 {
        f64::INFINITY
    }
    /// What input entry `i` is, for error messages (default `u[i]`).
    fn input_name(&self, i: usize) -> String {
        format!("u[{i}]")
    }
    /// What noise input `i` is, for error messages (default `w[i]`).
    fn noise_name(&self, i: usize) -> String {
        format!("w[{i}]")
    }
    /// $x_{k+1} = F(x, u, w)$.
    fn transition(
        &self, d: &mut Self::Data, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> Result<()>;
    /// $F(x_j, u, 0)$ for each column $x_j$ of `x` ($n_x × m$) into the same column of
    /// `x_next` ($n_x × m$): a filter's sigma points in one call, so that a model can
    /// check the batch once. The default checks the shapes and calls
    /// [`SystemModel::transition`] per column.
    fn transition_columns(
        &self, d: &mut Self::Data, x: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        let nx = self.nx();
        check_shape("x (one state per column)", x, nx, x.ncols())?;
        check_shape("x_next (one state per column)", x_next, nx, x.ncols())?;
        for c in 0..x.ncols() {
            let xc = &x.as_slice()[c * nx..(c + 1) * nx];
            let yc = &mut x_next.as_mut_slice()[c * nx..(c + 1) * nx];
            self.transition(d, xc, u, None, yc)?;
        }
        Ok(())
    }
    /// $F(x_j, u, w_j)$ for each column $(x_j; w_j)$ of `xw` ($(n_x + n_w) × m$) into
    /// the same column of `x_next` ($n_x × m$): the augmented UKF's sigma points in one
    /// call. The default checks the shapes and calls [`SystemModel::transition`] per
    /// column.
    fn transition_noise_columns(
        &self, d: &mut Self::Data, xw: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (nx, na) = (self.nx(), self.nx() + self.nw());
        check_shape("xw (one state and noise per column)", xw, na, xw.ncols())?;
        check_shape("x_next (one state per column)", x_next, nx, xw.ncols())?;
        for c in 0..xw.ncols() {
            let (xc, wc) = xw.as_slice()[c * na..(c + 1) * na].split_at(nx);
            let yc = &mut x_next.as_mut_slice()[c * nx..(c + 1) * nx];
            self.transition(d, xc, u, Some(wc), yc)?;
        }
        Ok(())
    }
}

/// A [`SystemModel`] that also gives its Jacobians: what the EKF, the smoother and the
/// Cramér–Rao bound need (the UKF needs only [`SystemModel`]).
pub trait LinearizedSystemModel: SystemModel {
    /// $F(x,u,0)$, $A = \partial F/\partial x$ ($n_x × n_x$) and, if asked,
    /// $B = \partial F/\partial w$ ($n_x × n_w$).
    fn transition_jacobians(
        &self, d: &mut Self::Data, x: &[f64], u: &[f64], x_next: &mut [f64], a: &mut DMatrix<f64>,
        b: Option<&mut DMatrix<f64>>,
    ) -> Result<()>;
}

/// A measurement $z_k = h(x_k, u_k) + v_k$, the paper's (3.3b).
pub trait MeasurementModel {
    /// Workspace of one evaluation thread.
    type Data;
    /// A fresh workspace.
    fn new_data(&self) -> Self::Data;
    /// State length $n_x$.
    fn nx(&self) -> usize;
    /// Measurement length $n_z$.
    fn nz(&self) -> usize;
    /// What measurement row `i` is, for error messages (default `z[i]`).
    fn measurement_name(&self, i: usize) -> String {
        format!("z[{i}]")
    }
    /// $z = h(x, u)$.
    fn measure(&self, d: &mut Self::Data, x: &[f64], u: &[f64], z: &mut [f64]) -> Result<()>;
    /// $h(x_j, u)$ for each column $x_j$ of `x` ($n_x × m$) into the same column of `z`
    /// ($n_z × m$). The default checks the shapes and calls [`MeasurementModel::measure`]
    /// per column.
    fn measure_columns(
        &self, d: &mut Self::Data, x: &DMatrix<f64>, u: &[f64], z: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (nx, nz) = (self.nx(), self.nz());
        check_shape("x (one state per column)", x, nx, x.ncols())?;
        check_shape("z (one measurement per column)", z, nz, x.ncols())?;
        for c in 0..x.ncols() {
            let xc = &x.as_slice()[c * nx..(c + 1) * nx];
            let zc = &mut z.as_mut_slice()[c * nz..(c + 1) * nz];
            self.measure(d, xc, u, zc)?;
        }
        Ok(())
    }
}

/// A [`MeasurementModel`] that also gives its Jacobian $H$ (the EKF's; the UKF needs
/// only [`MeasurementModel`]).
pub trait LinearizedMeasurementModel: MeasurementModel {
    /// $h(x,u)$ and $H = \partial h/\partial x$ ($n_z × n_x$).
    fn measure_jacobian(
        &self, d: &mut Self::Data, x: &[f64], u: &[f64], z: &mut [f64], h: &mut DMatrix<f64>,
    ) -> Result<()>;
}

/// A quantity of interest computed from the state, e.g. the tool position $p(q_a)$, with
/// its Jacobian so that its covariance $J P J^\top$ can be reported.
pub trait OutputModel {
    /// Workspace.
    type Data;
    /// A fresh workspace.
    fn new_data(&self) -> Self::Data;
    /// Output length $n_y$.
    fn ny(&self) -> usize;
    /// $y = g(x)$ and, if asked, $\partial g/\partial x$ ($n_y × n_x$).
    fn output(
        &self, d: &mut Self::Data, x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> Result<()>;
}

/// The output of a run or bound that reports none: [`crate::run::NO_OUTPUT`] is the
/// `None` whose type a plain `None` would leave the compiler to guess.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoOutput;

impl OutputModel for NoOutput {
    type Data = ();
    fn new_data(&self) {}
    fn ny(&self) -> usize {
        0
    }
    fn output(
        &self, _d: &mut (), _x: &[f64], _y: &mut [f64], _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        Ok(())
    }
}

// A model lent to a filter: `Ekf::new(&model, …)` and `Ukf::new(&model, …)` share one
// model, every method (the defaults a model overrides too) its own.
impl<T: SystemModel + ?Sized> SystemModel for &T {
    type Data = T::Data;
    fn new_data(&self) -> T::Data {
        (**self).new_data()
    }
    fn nx(&self) -> usize {
        (**self).nx()
    }
    fn nu(&self) -> usize {
        (**self).nu()
    }
    fn nw(&self) -> usize {
        (**self).nw()
    }
    fn state_name(&self, i: usize) -> String {
        (**self).state_name(i)
    }
    fn state_limit(&self, i: usize) -> f64 {
        (**self).state_limit(i)
    }
    fn input_name(&self, i: usize) -> String {
        (**self).input_name(i)
    }
    fn noise_name(&self, i: usize) -> String {
        (**self).noise_name(i)
    }
    fn transition(
        &self, d: &mut T::Data, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> Result<()> {
        (**self).transition(d, x, u, w, x_next)
    }
    fn transition_columns(
        &self, d: &mut T::Data, x: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        (**self).transition_columns(d, x, u, x_next)
    }
    fn transition_noise_columns(
        &self, d: &mut T::Data, xw: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        (**self).transition_noise_columns(d, xw, u, x_next)
    }
}

impl<T: LinearizedSystemModel + ?Sized> LinearizedSystemModel for &T {
    fn transition_jacobians(
        &self, d: &mut T::Data, x: &[f64], u: &[f64], x_next: &mut [f64], a: &mut DMatrix<f64>,
        b: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        (**self).transition_jacobians(d, x, u, x_next, a, b)
    }
}

impl<T: MeasurementModel + ?Sized> MeasurementModel for &T {
    type Data = T::Data;
    fn new_data(&self) -> T::Data {
        (**self).new_data()
    }
    fn nx(&self) -> usize {
        (**self).nx()
    }
    fn nz(&self) -> usize {
        (**self).nz()
    }
    fn measurement_name(&self, i: usize) -> String {
        (**self).measurement_name(i)
    }
    fn measure(&self, d: &mut T::Data, x: &[f64], u: &[f64], z: &mut [f64]) -> Result<()> {
        (**self).measure(d, x, u, z)
    }
    fn measure_columns(
        &self, d: &mut T::Data, x: &DMatrix<f64>, u: &[f64], z: &mut DMatrix<f64>,
    ) -> Result<()> {
        (**self).measure_columns(d, x, u, z)
    }
}

impl<T: LinearizedMeasurementModel + ?Sized> LinearizedMeasurementModel for &T {
    fn measure_jacobian(
        &self, d: &mut T::Data, x: &[f64], u: &[f64], z: &mut [f64], h: &mut DMatrix<f64>,
    ) -> Result<()> {
        (**self).measure_jacobian(d, x, u, z, h)
    }
}
