//! Discretisation of the continuous dynamics: $x_{k+1} = F(x_k, u_k, w_k)$ over one
//! sample $T_s$, with $u$ and the torque disturbance $w = (v_a, v_m)$ held constant
//! (zero-order hold), and its exact Jacobians.
//!
//! The paper integrates with forward Euler and names its errors an open problem; here
//! one sample is `substeps` steps of size $h = T_s/n$ of either scheme:
//! - [`Scheme::Euler`]: $x^+ = x + h f(x)$ ([`euler`]),
//! - [`Scheme::Rk4`]: the classical fourth-order Runge–Kutta step ([`rk4`]).
//!
//! The Jacobians are those of the discrete map itself, through every stage by the
//! chain rule, not of the continuous model: $A_k = \partial F/\partial x$ and
//! $B(x_k) = \partial F/\partial w$, so that the torque noise of the paper's (4.1)
//! enters as (4.2): $x_{k+1} \approx F(x_k,u_k) + B(x_k)v_k$ and
//! $Q_k = B(x_k)\,Q_v\,B(x_k)^\top$ ([`DiscreteRobot::process_noise`]).
//! $\partial F/\partial u$ equals the last N columns of $B$ (the motor torque and
//! $v_m$ enter alike).

pub mod euler;
pub mod rk4;

use crate::error::{Error, Result};
use crate::robot::{Robot, RobotData};
use ekf::check::{
    check_covariance_entries, check_finite_named, check_len, check_shape, column_entry,
    covariance_entry, jacobian_entry,
};
use ekf::linalg::gemm;
use nalgebra::{DMatrix, DVector};

/// An integration scheme for one sub-step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scheme {
    /// Forward Euler, order 1 (the paper's choice).
    Euler,
    /// Classical Runge–Kutta, order 4.
    Rk4,
}

impl std::str::FromStr for Scheme {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "euler" => Ok(Scheme::Euler),
            "rk4" => Ok(Scheme::Rk4),
            other => Err(Error::InvalidSetting {
                name: "scheme",
                reason: format!("unknown scheme {other:?}; expected \"euler\" or \"rk4\""),
            }),
        }
    }
}

/// How one sample is integrated: `substeps` steps of `scheme` of size `ts / substeps`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discretization {
    /// Integration scheme.
    pub scheme: Scheme,
    /// Sample time $T_s$ (s), > 0.
    pub ts: f64,
    /// Sub-steps per sample n ≥ 1 ("several time updates per sample").
    pub substeps: usize,
}

impl Discretization {
    /// Validated settings.
    pub fn new(scheme: Scheme, ts: f64, substeps: usize) -> Result<Self> {
        let d = Self {
            scheme,
            ts,
            substeps,
        };
        d.validate()?;
        Ok(d)
    }

    /// Check $T_s > 0$ finite and $1 \le n \le 10^4$.
    pub fn validate(&self) -> Result<()> {
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(Error::InvalidSetting {
                name: "ts",
                reason: format!("sample time must be finite and > 0, got {}", self.ts),
            });
        }
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(Error::InvalidSetting {
                name: "substeps",
                reason: format!("must be between 1 and 10000, got {}", self.substeps),
            });
        }
        Ok(())
    }

    /// Sub-step size $h = T_s / n$.
    pub fn h(&self) -> f64 {
        self.ts / self.substeps as f64
    }

    /// Evaluations of $f$ per sample.
    pub fn evaluations_per_sample(&self) -> usize {
        self.substeps
            * match self.scheme {
                Scheme::Euler => 1,
                Scheme::Rk4 => 4,
            }
    }
}

/// A robot with a discretisation: the discrete model $F$ of the paper's (3.3a).
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteRobot {
    robot: Robot,
    disc: Discretization,
}

/// Workspace of a [`DiscreteRobot`]: stage states, stage Jacobians and accumulators.
#[derive(Clone, Debug)]
pub struct DiscreteData {
    pub(crate) robot: RobotData,
    pub(crate) s: DVector<f64>,
    pub(crate) stage: DVector<f64>,
    pub(crate) k: [DVector<f64>; 4],
    /// Continuous Jacobians at the current stage.
    pub(crate) fx: DMatrix<f64>,
    pub(crate) fw: DMatrix<f64>,
    /// Stage derivatives $D_i = \partial k_i/\partial x$, $E_i = \partial k_i/\partial w$.
    pub(crate) d_prev: DMatrix<f64>,
    pub(crate) d_next: DMatrix<f64>,
    pub(crate) e_prev: DMatrix<f64>,
    pub(crate) e_next: DMatrix<f64>,
    /// One sub-step's $\Phi$ and $\Gamma$ (from the second sub-step on).
    pub(crate) phi_step: DMatrix<f64>,
    pub(crate) gam_step: DMatrix<f64>,
    tmp_x: DMatrix<f64>,
    tmp_w: DMatrix<f64>,
    /// $A$, $B$ and $BQ_v$ of [`DiscreteRobot::process_noise`].
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    bq: DMatrix<f64>,
    x_next: DVector<f64>,
    /// The second thread's workspace for batches of columns ([`crate::parallel`]).
    helper: Option<Box<DiscreteData>>,
}

impl DiscreteData {
    /// [`RobotData::share_configuration`] for this workspace and its helper, of a batch
    /// whose first column begins with the state `x0` (`None` ends the batch): its $q_a$,
    /// and with `rk4_h` also the $q_a$ of its second RK4 stage of size $h$, which the
    /// columns that change only $\dot q_m$ share too.
    fn share_configuration(&mut self, x0: Option<&[f64]>, rk4_h: Option<f64>) {
        let n = self.stage.len() / 4;
        match (x0.and_then(|x| x.get(..4 * n)), rk4_h) {
            (Some(x), Some(h)) => {
                // the stage vector as scratch: the batch's own steps overwrite it after
                let second = &mut self.stage.as_mut_slice()[..n];
                rk4::second_stage_configuration(h, x, second);
                self.robot.share_configuration(&[&x[..n], second]);
            }
            (Some(x), None) => self.robot.share_configuration(&[&x[..n]]),
            (None, _) => self.robot.share_configuration(&[]),
        }
        if let Some(h) = self.helper.as_deref_mut() {
            h.share_configuration(x0, rk4_h);
        }
    }
}

impl crate::parallel::WithHelper for DiscreteData {
    fn helper(&mut self) -> &mut Option<Box<Self>> {
        &mut self.helper
    }
}

/// Workspace of [`DiscreteRobot::step_parameter_jacobians`]: the stage torques $S_i$
/// (2N × p) and stage derivatives $G_i$ (4N × p) of the parameters.
#[derive(Clone, Debug)]
pub struct ParameterData {
    pub(crate) s: DMatrix<f64>,
    pub(crate) g_prev: DMatrix<f64>,
    pub(crate) g_next: DMatrix<f64>,
    step: DMatrix<f64>,
    tmp: DMatrix<f64>,
}

/// The parameter part of one sub-step's Jacobians: which parameters, their workspace,
/// and where $\partial x^+/\partial\theta$ goes.
pub(crate) struct ParameterStep<'a> {
    pub(crate) params: &'a [crate::PhysicalParameter],
    pub(crate) data: &'a mut ParameterData,
    pub(crate) out: &'a mut DMatrix<f64>,
}

impl DiscreteData {
    /// The robot workspace inside (for evaluating $h$ with the same data).
    pub fn robot_data(&mut self) -> &mut RobotData {
        &mut self.robot
    }
}

impl DiscreteRobot {
    /// The discrete model of `robot` with the settings `disc` (validated).
    pub fn new(robot: Robot, disc: Discretization) -> Result<Self> {
        disc.validate()?;
        Ok(Self { robot, disc })
    }

    /// The continuous model.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The continuous model, to set in place (a workspace's copy that follows the
    /// parameter states of [`crate::estimation::ParameterSystem`]).
    pub(crate) fn robot_mut(&mut self) -> &mut Robot {
        &mut self.robot
    }

    /// The discretisation settings.
    pub fn discretization(&self) -> &Discretization {
        &self.disc
    }

    /// A workspace for this model (with a second one inside for the second thread of
    /// [`crate::parallel`], from [`crate::parallel::MIN_STATES`] states on).
    pub fn new_data(&self) -> DiscreteData {
        let mut d = self.new_serial_data();
        if self.robot.n_state() >= crate::parallel::MIN_STATES {
            d.helper = Some(Box::new(self.new_serial_data()));
        }
        d
    }

    /// A workspace for one thread.
    fn new_serial_data(&self) -> DiscreteData {
        let nx = self.robot.n_state();
        let nw = self.robot.n_disturbance();
        let v = || DVector::zeros(nx);
        DiscreteData {
            robot: self.robot.new_serial_data(),
            s: v(),
            stage: v(),
            k: [v(), v(), v(), v()],
            fx: DMatrix::zeros(nx, nx),
            fw: DMatrix::zeros(nx, nw),
            d_prev: DMatrix::zeros(nx, nx),
            d_next: DMatrix::zeros(nx, nx),
            e_prev: DMatrix::zeros(nx, nw),
            e_next: DMatrix::zeros(nx, nw),
            phi_step: DMatrix::zeros(nx, nx),
            gam_step: DMatrix::zeros(nx, nw),
            tmp_x: DMatrix::zeros(nx, nx),
            tmp_w: DMatrix::zeros(nx, nw),
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nw),
            bq: DMatrix::zeros(nx, nw),
            x_next: v(),
            helper: None,
        }
    }

    fn check(&self, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &[f64]) -> Result<()> {
        let r = &self.robot;
        check_len("x", x, r.n_state())?;
        check_finite_named("x", x, |i| r.state_name(i))?;
        check_len("u", u, r.n_input())?;
        check_finite_named("u", u, |i| r.input_name(i))?;
        if let Some(w) = w {
            check_len("w (torque disturbance)", w, r.n_disturbance())?;
            check_finite_named("w (torque disturbance)", w, |i| r.disturbance_name(i))?;
        }
        check_len("x_next", x_next, r.n_state())?;
        Ok(())
    }

    /// One sample: $x_{k+1} = F(x_k, u_k, w_k)$ into `x_next` (length 4N).
    pub fn step(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> Result<()> {
        self.check(x, u, w, x_next)?;
        self.step_unchecked(d, self.disc.h(), x, u, w, x_next)?;
        check_finite_named("F(x, u)", x_next, |i| self.robot.state_name(i))?;
        Ok(())
    }

    /// [`Self::step`] for each column of `x` (4N × m) into the same column of `x_next`
    /// (4N × m), e.g. a filter's sigma points: the sizes and `u` are checked once for the
    /// batch rather than once per column. Large batches of large robots go over two
    /// threads inside a rayon pool ([`crate::parallel`]).
    pub fn step_columns(
        &self, d: &mut DiscreteData, x: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.step_batch(d, x, false, u, x_next)
    }

    /// [`Self::step`] with $w_j$ for each column $(x_j; w_j)$ of `xw` ((4N + 2N) × m)
    /// into the same column of `x_next` (4N × m): the augmented UKF's sigma points, as
    /// [`Self::step_columns`].
    pub fn step_noise_columns(
        &self, d: &mut DiscreteData, xw: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.step_batch(d, xw, true, u, x_next)
    }

    /// [`Self::step_columns`] (`with_noise` false) or [`Self::step_noise_columns`].
    fn step_batch(
        &self, d: &mut DiscreteData, x: &DMatrix<f64>, with_noise: bool, u: &[f64],
        x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (r, nx) = (&self.robot, self.robot.n_state());
        let rows = if with_noise {
            nx + r.n_disturbance()
        } else {
            nx
        };
        let row_name = |k: usize| match k.checked_sub(nx) {
            None => r.state_name(k),
            Some(j) => r.disturbance_name(j),
        };
        let what = if with_noise { "xw" } else { "x" };
        check_shape(what, x, rows, x.ncols())?;
        check_shape("x_next", x_next, nx, x.ncols())?;
        check_finite_named(what, x.as_slice(), |i| column_entry(row_name, rows, i))?;
        check_len("u", u, r.n_input())?;
        check_finite_named("u", u, |i| r.input_name(i))?;
        let h = self.disc.h();
        // the first column's q_a, which three quarters of a UKF's points share at their
        // first stage, and its second-stage q_a, which a quarter share at their second
        let rk4_h = (self.disc.scheme == Scheme::Rk4).then_some(h);
        d.share_configuration(Some(x.as_slice()), rk4_h);
        let done = crate::parallel::for_each_column_of(
            d,
            x.as_slice(),
            rows,
            x_next.as_mut_slice(),
            nx,
            |d, xc, yc| {
                let (xc, w) = if with_noise {
                    let (xc, w) = xc.split_at(nx);
                    (xc, Some(w))
                } else {
                    (xc, None)
                };
                self.step_unchecked(d, h, xc, u, w, yc)
            },
        );
        d.share_configuration(None, None);
        done?;
        check_finite_named("F(x, u)", x_next.as_slice(), |i| {
            column_entry(|k| r.state_name(k), nx, i)
        })?;
        Ok(())
    }

    /// The sub-steps of [`Self::step`] for checked arguments, without the final check.
    #[inline]
    fn step_unchecked(
        &self, d: &mut DiscreteData, h: f64, x: &[f64], u: &[f64], w: Option<&[f64]>,
        x_next: &mut [f64],
    ) -> Result<()> {
        if self.disc.substeps == 1 && self.disc.scheme == Scheme::Rk4 {
            // one RK4 sub-step straight from x into x_next, its stages in registers
            return rk4::step_into(&self.robot, d, h, x, u, w, x_next);
        }
        d.s.as_mut_slice().copy_from_slice(x);
        for _ in 0..self.disc.substeps {
            match self.disc.scheme {
                Scheme::Euler => euler::step(&self.robot, d, h, u, w)?,
                Scheme::Rk4 => rk4::step(&self.robot, d, h, u, w)?,
            }
        }
        x_next.copy_from_slice(d.s.as_slice());
        Ok(())
    }

    /// One sample with its exact Jacobians: `fx` = $\partial F/\partial x$ (4N × 4N) and,
    /// if given, `fw` = $B = \partial F/\partial w$ (4N × 2N).
    pub fn step_jacobians(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
        fx: &mut DMatrix<f64>, fw: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        self.step_jacobians_with(d, x, u, w, x_next, fx, fw, None)
    }

    /// A workspace for [`Self::step_parameter_jacobians`] with `p` parameters.
    pub fn new_parameter_data(&self, p: usize) -> ParameterData {
        let (nx, nw) = (self.robot.n_state(), self.robot.n_disturbance());
        ParameterData {
            s: DMatrix::zeros(nw, p),
            g_prev: DMatrix::zeros(nx, p),
            g_next: DMatrix::zeros(nx, p),
            step: DMatrix::zeros(nx, p),
            tmp: DMatrix::zeros(nx, p),
        }
    }

    /// [`Self::step_jacobians`] and the exact $\partial F/\partial\theta$ (4N × p) of
    /// the joint parameters `params` ([`crate::Quantity::is_joint`]) into `fp`, through
    /// every stage and sub-step as $\partial F/\partial w$ is (the parameters are held
    /// over the sample, as $w$ is): the transition Jacobian of the joint state and
    /// parameter EKF ([`crate::estimation::ParameterSystem`]). `pd` is from
    /// [`Self::new_parameter_data`] for `params.len()`.
    #[allow(clippy::too_many_arguments)]
    pub fn step_parameter_jacobians(
        &self, d: &mut DiscreteData, pd: &mut ParameterData, params: &[crate::PhysicalParameter],
        x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64], fx: &mut DMatrix<f64>,
        fw: Option<&mut DMatrix<f64>>, fp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (nx, p) = (self.robot.n_state(), params.len());
        if let Some(q) = params
            .iter()
            .find(|q| !q.quantity.is_joint() || q.index >= self.robot.n_joints())
        {
            return Err(Error::InvalidSetting {
                name: "parameters",
                reason: format!("{q} is not a joint quantity of this robot"),
            });
        }
        check_shape("fp = ∂F/∂θ", fp, nx, p)?;
        check_shape("parameter workspace", &pd.g_prev, nx, p)?;
        self.step_jacobians_with(d, x, u, w, x_next, fx, fw, Some((params, pd, fp)))
    }

    #[allow(clippy::too_many_arguments)]
    fn step_jacobians_with(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
        fx: &mut DMatrix<f64>, mut fw: Option<&mut DMatrix<f64>>,
        mut par: Option<(
            &[crate::PhysicalParameter],
            &mut ParameterData,
            &mut DMatrix<f64>,
        )>,
    ) -> Result<()> {
        self.check(x, u, w, x_next)?;
        let nx = self.robot.n_state();
        check_shape("fx", fx, nx, nx)?;
        if let Some(fw) = fw.as_deref() {
            check_shape("fw", fw, nx, self.robot.n_disturbance())?;
        }
        let h = self.disc.h();
        d.s.as_mut_slice().copy_from_slice(x);
        // the first sub-step writes Φ, Γ, ∂F/∂θ straight into fx, fw, fp; later ones into
        // phi_step, gam_step, pd.step and the chain rule: Φ ← Φ_i Φ, Γ ← Φ_i Γ + Γ_i,
        // ∂F/∂θ ← Φ_i ∂F/∂θ + G_i
        let mut phi_step = std::mem::take(&mut d.phi_step);
        let mut gam_step = std::mem::take(&mut d.gam_step);
        let mut p_step = par
            .as_mut()
            .map(|(_, pd, _)| std::mem::take(&mut pd.step))
            .unwrap_or_default();
        let mut r = Ok(());
        for i in 0..self.disc.substeps {
            let (phi, gam) = if i == 0 {
                (&mut *fx, fw.as_deref_mut())
            } else {
                (&mut phi_step, fw.is_some().then_some(&mut gam_step))
            };
            let ps = par.as_mut().map(|(params, pd, fp)| ParameterStep {
                params,
                data: pd,
                out: if i == 0 { fp } else { &mut p_step },
            });
            r = match self.disc.scheme {
                Scheme::Euler => euler::step_jacobians(&self.robot, d, h, u, w, phi, gam, ps),
                Scheme::Rk4 => rk4::step_jacobians(&self.robot, d, h, u, w, phi, gam, ps),
            };
            if r.is_err() {
                break;
            }
            if i > 0 {
                if let Some(fw) = fw.as_deref_mut() {
                    d.tmp_w.copy_from(&gam_step);
                    gemm(&mut d.tmp_w, 1.0, &phi_step, fw, 1.0);
                    fw.copy_from(&d.tmp_w);
                }
                if let Some((_, pd, fp)) = par.as_mut() {
                    pd.tmp.copy_from(&p_step);
                    gemm(&mut pd.tmp, 1.0, &phi_step, fp, 1.0);
                    fp.copy_from(&pd.tmp);
                }
                gemm(&mut d.tmp_x, 1.0, &phi_step, fx, 0.0);
                fx.copy_from(&d.tmp_x);
            }
        }
        d.phi_step = phi_step;
        d.gam_step = gam_step;
        if let Some((_, pd, _)) = par.as_mut() {
            pd.step = p_step;
        }
        r?;
        x_next.copy_from_slice(d.s.as_slice());
        let r = &self.robot;
        check_finite_named("F(x, u)", x_next, |i| r.state_name(i))?;
        check_finite_named("∂F/∂x", fx.as_slice(), |i| {
            jacobian_entry(|k| r.state_name(k), |k| r.state_name(k), nx, i)
        })?;
        if let Some((params, _, fp)) = par {
            check_finite_named("∂F/∂θ", fp.as_slice(), |i| {
                format!(
                    "row {} ({}), column {}",
                    i % nx,
                    r.state_name(i % nx),
                    params[i / nx]
                )
            })?;
        }
        Ok(())
    }

    /// Discrete process noise of the torque disturbances, the paper's (4.2):
    /// $Q = B(x)\,Q_v\,B(x)^\top$ (4N × 4N) with $B = \partial F/\partial w$ at $(x, u)$ and
    /// $Q_v$ (2N × 2N) the covariance of $w = (v_a, v_m)$ held over the sample: finite,
    /// symmetric, with variances ≥ 0 and correlations at most one (checked without
    /// allocating by [`ekf::check::check_covariance_entries`]), else
    /// [`Error::NotCovariance`].
    pub fn process_noise(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], qv: &DMatrix<f64>, q: &mut DMatrix<f64>,
    ) -> Result<()> {
        let nx = self.robot.n_state();
        let nw = self.robot.n_disturbance();
        check_covariance_entries("Qv", qv, nw, |k| self.robot.disturbance_name(k))?;
        check_shape("Q", q, nx, nx)?;
        let mut x_next = std::mem::take(&mut d.x_next);
        let mut fx = std::mem::take(&mut d.a);
        let mut b = std::mem::take(&mut d.b);
        let r = self.step_jacobians(d, x, u, None, x_next.as_mut_slice(), &mut fx, Some(&mut b));
        d.x_next = x_next;
        d.a = fx;
        if let Err(e) = r {
            d.b = b; // the workspace stays whole for the next call
            return Err(e);
        }
        gemm(&mut d.bq, 1.0, &b, qv, 0.0);
        // Q = (B Qv) Bᵀ, the upper triangle mirrored so that Q is exactly symmetric
        for c in 0..nx {
            for r in 0..=c {
                let mut s = 0.0;
                for k in 0..nw {
                    s += d.bq[(r, k)] * b[(c, k)];
                }
                q[(r, c)] = s;
                q[(c, r)] = s;
            }
        }
        d.b = b;
        // B and Qv finite, their product may still overflow (a huge Qv, a huge ts)
        Ok(check_finite_named("Q = B Qv Bᵀ", q.as_slice(), |i| {
            covariance_entry(|k| self.robot.state_name(k), nx, i)
        })?)
    }
}

#[cfg(test)]
mod tests {
    use super::{DiscreteRobot, Discretization, Scheme};
    use nalgebra::DMatrix;

    #[test]
    fn process_noise_refuses_a_qv_that_is_no_covariance() {
        let model = DiscreteRobot::new(
            crate::Robot::two_axis_nominal(),
            Discretization::new(Scheme::Rk4, 5e-4, 1).unwrap(),
        )
        .unwrap();
        let mut d = model.new_data();
        let (x, u) = ([0.3, -0.2, 0.3, -0.2, 0.1, 0.0, 0.1, 0.0], [0.0, 0.0]);
        let mut q = DMatrix::zeros(8, 8);
        let mut refused = |qv: DMatrix<f64>| {
            let e = model
                .process_noise(&mut d, &x, &u, &qv, &mut q)
                .unwrap_err();
            // the messages asserted below name the matrix ("Qv …")
            match e {
                crate::Error::NotCovariance(_) => e.to_string(),
                other => panic!("{other}"),
            }
        };
        let negative = -DMatrix::<f64>::identity(4, 4);
        assert_eq!(
            refused(negative),
            "Qv is not positive semi-definite: the variance of va of joint 1 (row 0) is -1e0"
        );
        // the pair named is the one that differs most, not the first
        let mut lopsided = DMatrix::<f64>::identity(4, 4);
        lopsided[(0, 1)] = 0.25;
        lopsided[(0, 3)] = 0.5;
        assert_eq!(
            refused(lopsided),
            "Qv is not symmetric: entry (0, 3) is 5e-1 but (3, 0) is 0e0"
        );
        let mut too_correlated = DMatrix::<f64>::identity(4, 4);
        too_correlated[(1, 2)] = 1.5;
        too_correlated[(2, 1)] = 1.5;
        assert_eq!(
            refused(too_correlated),
            "Qv is not positive semi-definite: the covariance of va of joint 2 and vm of joint 1 \
             is 1.5e0, beyond √(product of their variances) = 1e0"
        );
        // a covariance with the largest correlation there can be (one) passes, and gives a
        // symmetric Q
        let mut full = DMatrix::from_element(4, 4, 2.0);
        full.fill_diagonal(2.0);
        model.process_noise(&mut d, &x, &u, &full, &mut q).unwrap();
        assert_eq!(q, q.transpose());
    }

    #[test]
    fn columns_that_change_only_the_motor_rates_are_served_at_both_shared_stages() {
        // the mean and two columns that differ from it in q̇_m alone: at their first RK4
        // stage they share the mean's (q_a, q̇_a), at their second its second-stage q_a;
        // a stage sum that no longer matched rk4::second_stage_configuration would leave
        // the second slot unserved (and the results unchanged)
        for robot in crate::robot::one_of_each_arm() {
            let (n, nx) = (robot.n_joints(), robot.n_state());
            let model = DiscreteRobot::new(
                robot.clone(),
                Discretization::new(Scheme::Rk4, 5e-4, 1).unwrap(),
            )
            .unwrap();
            let x: Vec<f64> = (0..nx).map(|i| 0.1 + 0.03 * i as f64).collect();
            let cols = DMatrix::from_fn(nx, 3, |i, j| {
                x[i] + if j > 0 && i == 3 * n + j - 1 {
                    0.2
                } else {
                    0.0
                }
            });
            let mut d = model.new_data();
            let mut next = DMatrix::zeros(nx, 3);
            model
                .step_columns(&mut d, &cols, &vec![0.0; n], &mut next)
                .unwrap();
            assert_eq!(d.robot.shared_hits(), [2, 2], "{n} joints");
        }
    }
}
