//! Bias states: the state augmented with sensor biases that follow a random walk, so a
//! constant offset (sim3's accelerometer bias) is estimated online.
//!
//! Augmented state $(x, b)$, $b \in \mathbb R^{n_b}$: $b_{k+1} = b_k + w_b$,
//! $z = h(x,u) + E b$ where $E$ puts bias $i$ on measurement row `rows[i]`. The
//! augmented noise input is $(w, w_b)$, so $B_{aug} = \mathrm{blockdiag}(B, I)$ and a
//! random-walk variance per bias enters through the same $Q_v$ mechanism.
//!
//! In errors the bias states are named after the rows they add to ("bias of measurement
//! row 3") when the system knows them ([`BiasSystem::for_rows`]), the other entries by the
//! underlying models' names.

use crate::check::{check_len, check_shape};
use crate::error::{Error, Result};
use crate::model::{
    LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, OutputModel, SystemModel,
};
use nalgebra::DMatrix;

/// The largest physical sensor bias, in the sensor's units (m/s², rad/s): a prior bias
/// (or its standard deviation) beyond it is refused (see
/// [`SystemModel::state_limit`]).
pub const BIAS_LIMIT: f64 = 1e3;

/// A system augmented with `nb` random-walk bias states.
#[derive(Clone, Debug)]
pub struct BiasSystem<S> {
    /// The underlying system.
    pub inner: S,
    nb: usize,
    /// The measurement row of each bias, if known (for the names of the bias states).
    rows: Option<Vec<usize>>,
}

/// A measurement with biases added to some rows.
#[derive(Clone, Debug)]
pub struct BiasMeasurement<M> {
    /// The underlying measurement.
    pub inner: M,
    rows: Vec<usize>,
}

/// An output of the underlying state (biases ignored).
#[derive(Clone, Debug)]
pub struct BiasOutput<O> {
    /// The underlying output.
    pub inner: O,
    nx: usize,
}

/// Workspace of the bias wrappers.
#[derive(Clone, Debug)]
pub struct BiasData<D> {
    inner: D,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    h: DMatrix<f64>,
    w: Vec<f64>,
}

impl<S: SystemModel> BiasSystem<S> {
    /// Augment `inner` with `nb` bias states (named "bias state i" in errors).
    pub fn new(inner: S, nb: usize) -> Self {
        Self {
            inner,
            nb,
            rows: None,
        }
    }

    /// Augment `inner` with one bias state per entry of `rows`, the measurement rows the
    /// biases add to (those of the [`BiasMeasurement`]): the same filter as
    /// [`BiasSystem::new`] with `rows.len()` states, whose errors name bias `i` "bias of
    /// measurement row `rows[i]`".
    pub fn for_rows(inner: S, rows: Vec<usize>) -> Self {
        Self {
            inner,
            nb: rows.len(),
            rows: Some(rows),
        }
    }

    /// What bias state `i` (counted from the first bias) is.
    fn bias_name(&self, i: usize) -> String {
        match self.rows.as_ref().and_then(|r| r.get(i)) {
            Some(r) => format!("bias of measurement row {r}"),
            None => format!("bias state {i}"),
        }
    }
}

impl<M: MeasurementModel> BiasMeasurement<M> {
    /// Bias `i` adds to measurement row `rows[i]`.
    pub fn new(inner: M, rows: Vec<usize>) -> Result<Self> {
        if let Some(&r) = rows.iter().find(|&&r| r >= inner.nz()) {
            return Err(Error::InvalidSetting {
                name: "bias rows",
                reason: format!("row {r} is past the measurement's {} rows", inner.nz()),
            });
        }
        Ok(Self { inner, rows })
    }

    /// The measurement row of each bias.
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }
}

impl<O: OutputModel> BiasOutput<O> {
    /// `nx` is the state length of the underlying system.
    pub fn new(inner: O, nx: usize) -> Self {
        Self { inner, nx }
    }
}

impl<S: SystemModel> SystemModel for BiasSystem<S> {
    type Data = BiasData<S::Data>;
    fn new_data(&self) -> Self::Data {
        let (n, nw) = (self.inner.nx(), self.inner.nw());
        BiasData {
            inner: self.inner.new_data(),
            a: DMatrix::zeros(n, n),
            b: DMatrix::zeros(n, nw),
            h: DMatrix::zeros(0, 0),
            w: vec![0.0; nw],
        }
    }
    fn nx(&self) -> usize {
        self.inner.nx() + self.nb
    }
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    fn nw(&self) -> usize {
        self.inner.nw() + self.nb
    }
    fn state_name(&self, i: usize) -> String {
        match i.checked_sub(self.inner.nx()) {
            None => self.inner.state_name(i),
            Some(k) => self.bias_name(k),
        }
    }
    fn state_limit(&self, i: usize) -> f64 {
        match i.checked_sub(self.inner.nx()) {
            None => self.inner.state_limit(i),
            Some(_) => BIAS_LIMIT,
        }
    }
    fn input_name(&self, i: usize) -> String {
        self.inner.input_name(i)
    }
    fn noise_name(&self, i: usize) -> String {
        match i.checked_sub(self.inner.nw()) {
            None => self.inner.noise_name(i),
            Some(k) => format!("random walk of the {}", self.bias_name(k)),
        }
    }
    fn transition(
        &self, d: &mut Self::Data, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> Result<()> {
        let (n, nw) = (self.inner.nx(), self.inner.nw());
        check_len("x", x, self.nx())?;
        check_len("x_next", x_next, self.nx())?;
        if let Some(w) = w {
            check_len("w", w, self.nw())?;
        }
        match w {
            Some(w) => {
                d.w.copy_from_slice(&w[..nw]);
                self.inner
                    .transition(&mut d.inner, &x[..n], u, Some(&d.w), &mut x_next[..n])?;
                for i in 0..self.nb {
                    x_next[n + i] = x[n + i] + w[nw + i];
                }
            }
            None => {
                self.inner
                    .transition(&mut d.inner, &x[..n], u, None, &mut x_next[..n])?;
                x_next[n..].copy_from_slice(&x[n..]);
            }
        }
        Ok(())
    }
}

impl<S: LinearizedSystemModel> LinearizedSystemModel for BiasSystem<S> {
    fn transition_jacobians(
        &self, d: &mut <Self as SystemModel>::Data, x: &[f64], u: &[f64], x_next: &mut [f64],
        a: &mut DMatrix<f64>, b: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        let (n, nw) = (self.inner.nx(), self.inner.nw());
        check_len("x", x, self.nx())?;
        check_len("x_next", x_next, self.nx())?;
        check_shape("A = ∂F/∂x", a, self.nx(), self.nx())?;
        if let Some(b) = b.as_deref() {
            check_shape("B = ∂F/∂w", b, self.nx(), self.nw())?;
        }
        let want_b = b.is_some();
        self.inner.transition_jacobians(
            &mut d.inner,
            &x[..n],
            u,
            &mut x_next[..n],
            &mut d.a,
            if want_b { Some(&mut d.b) } else { None },
        )?;
        x_next[n..].copy_from_slice(&x[n..]);
        a.fill(0.0);
        a.view_mut((0, 0), (n, n)).copy_from(&d.a);
        for i in 0..self.nb {
            a[(n + i, n + i)] = 1.0;
        }
        if let Some(b) = b {
            b.fill(0.0);
            b.view_mut((0, 0), (n, nw)).copy_from(&d.b);
            for i in 0..self.nb {
                b[(n + i, nw + i)] = 1.0;
            }
        }
        Ok(())
    }
}

impl<M: MeasurementModel> MeasurementModel for BiasMeasurement<M> {
    type Data = BiasData<M::Data>;
    fn new_data(&self) -> Self::Data {
        BiasData {
            inner: self.inner.new_data(),
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, 0),
            h: DMatrix::zeros(self.inner.nz(), self.inner.nx()),
            w: Vec::new(),
        }
    }
    fn nx(&self) -> usize {
        self.inner.nx() + self.rows.len()
    }
    fn nz(&self) -> usize {
        self.inner.nz()
    }
    fn measurement_name(&self, i: usize) -> String {
        self.inner.measurement_name(i)
    }
    fn measure(&self, d: &mut Self::Data, x: &[f64], u: &[f64], z: &mut [f64]) -> Result<()> {
        let n = self.inner.nx();
        check_len("x", x, self.nx())?;
        check_len("z", z, self.nz())?;
        self.inner.measure(&mut d.inner, &x[..n], u, z)?;
        for (i, &r) in self.rows.iter().enumerate() {
            z[r] += x[n + i];
        }
        Ok(())
    }
}

impl<M: LinearizedMeasurementModel> LinearizedMeasurementModel for BiasMeasurement<M> {
    fn measure_jacobian(
        &self, d: &mut <Self as MeasurementModel>::Data, x: &[f64], u: &[f64], z: &mut [f64],
        h: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (n, nz) = (self.inner.nx(), self.inner.nz());
        check_len("x", x, self.nx())?;
        check_len("z", z, self.nz())?;
        check_shape("H = ∂h/∂x", h, nz, self.nx())?;
        self.inner
            .measure_jacobian(&mut d.inner, &x[..n], u, z, &mut d.h)?;
        h.fill(0.0);
        h.view_mut((0, 0), (nz, n)).copy_from(&d.h);
        for (i, &r) in self.rows.iter().enumerate() {
            z[r] += x[n + i];
            h[(r, n + i)] = 1.0;
        }
        Ok(())
    }
}

impl<O: OutputModel> OutputModel for BiasOutput<O> {
    type Data = (O::Data, DMatrix<f64>);
    fn new_data(&self) -> Self::Data {
        (
            self.inner.new_data(),
            DMatrix::zeros(self.inner.ny(), self.nx),
        )
    }
    fn ny(&self) -> usize {
        self.inner.ny()
    }
    fn output(
        &self, d: &mut Self::Data, x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        let n = self.nx;
        if x.len() < n {
            return Err(Error::DimensionMismatch {
                what: "x",
                expected: format!("length ≥ {n} (the underlying state, then the biases)"),
                got: format!("length {}", x.len()),
            });
        }
        check_len("y", y, self.inner.ny())?;
        if let Some(j) = jac.as_deref() {
            check_shape("∂g/∂x", j, self.inner.ny(), x.len())?;
        }
        match jac {
            None => self.inner.output(&mut d.0, &x[..n], y, None),
            Some(j) => {
                self.inner.output(&mut d.0, &x[..n], y, Some(&mut d.1))?;
                j.fill(0.0);
                j.view_mut((0, 0), (self.inner.ny(), n)).copy_from(&d.1);
                Ok(())
            }
        }
    }
}
