//! Joint state and parameter estimation: the robot's state augmented with joint
//! parameters $\theta$ (any of $k_1$, $k_3$, $d$, $f_v$, $f_c$, $J_m$ per joint) that
//! follow a random walk, so that an EKF or UKF tracks slowly drifting parameters (the
//! friction as the gearbox warms up) online.
//!
//! The parameters are positive, so their states are their logarithms
//! $\varphi = \ln\theta$ (as in the offline identification): no sigma point or update
//! can make a motor inertia negative, the random walk is relative (a standard deviation
//! of $\sigma$ per √s is $\sigma$ of the value), and every parameter state is of order
//! one whatever its unit. Augmented state $(x, \varphi)$, $x$ of length 4N, $\varphi$
//! of length p:
//! $$x_{k+1} = F(x_k, u_k, w_k;e^{\varphi_k}),\qquad \varphi_{k+1} = \varphi_k + w_{\varphi,k},
//!   \qquad z_k = h(x_k, u_k;e^{\varphi_k}) + v_k,$$
//! with noise inputs $(w, w_\varphi)$, so that the random walk's variance per sample
//! enters through the same $Q_v$ as the torque noise. The Jacobians are exact:
//! $$A = \begin{pmatrix}\partial F/\partial x & (\partial F/\partial\theta)\,\Theta\\ 0 & I\end{pmatrix},
//!   \quad B = \begin{pmatrix}\partial F/\partial w & 0\\ 0 & I\end{pmatrix},\quad
//!   H = \begin{pmatrix}\partial h/\partial x & (\partial h/\partial\theta)\,\Theta\end{pmatrix},$$
//! $\Theta = \mathrm{diag}(\theta)$, $\partial F/\partial\theta$ through every
//! integration stage ([`DiscreteRobot::step_parameter_jacobians`]) and
//! $\partial h/\partial\theta$ from the accelerometer's dependence on $\ddot q_a$
//! ([`Robot::measurement_parameter_jacobian`]).
//!
//! The models stay immutable: each workspace holds its own copy of the robot, whose
//! parameters it sets in place to the $\theta$ of the state it evaluates (no
//! allocation), so that sigma points with different $\theta$ each see their own robot.

use crate::discretize::{DiscreteData, DiscreteRobot, ParameterData};
use crate::physical::PhysicalParameter;
use crate::robot::{Robot, RobotData};
use ekf::check::{check_len, check_shape};
use ekf::model::{
    LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, SystemModel,
};
use ekf::{Error, Result};
use nalgebra::DMatrix;

/// The discrete robot with the logarithms of joint parameters as random-walk states.
#[derive(Clone, Debug)]
pub struct ParameterSystem {
    model: DiscreteRobot,
    params: Vec<PhysicalParameter>,
}

/// The robot's measurement on the augmented state $(x, \ln\theta)$.
#[derive(Clone, Debug)]
pub struct ParameterMeasurement {
    robot: Robot,
    params: Vec<PhysicalParameter>,
}

/// Workspace of a [`ParameterSystem`]: the robot copy that follows $\theta$, its
/// discretisation's workspace and the Jacobian blocks.
#[derive(Clone, Debug)]
pub struct ParameterSystemData {
    model: DiscreteRobot,
    d: DiscreteData,
    pd: ParameterData,
    fx: DMatrix<f64>,
    fw: DMatrix<f64>,
    fp: DMatrix<f64>,
}

/// Workspace of a [`ParameterMeasurement`].
#[derive(Clone, Debug)]
pub struct ParameterMeasurementData {
    robot: Robot,
    d: RobotData,
    hx: DMatrix<f64>,
    hp: DMatrix<f64>,
}

/// Check that every parameter is a joint quantity of `robot`.
fn check_params(robot: &Robot, params: &[PhysicalParameter]) -> Result<()> {
    if params.is_empty() {
        return Err(Error::InvalidSetting {
            name: "estimated parameters",
            reason: "no parameter given".into(),
        });
    }
    if let Some(p) = params
        .iter()
        .find(|p| !p.quantity.is_joint() || p.index >= robot.n_joints())
    {
        return Err(Error::InvalidSetting {
            name: "estimated parameters",
            reason: format!(
                "{p} cannot be estimated online: only the joint quantities k1, k3, d, fv, \
                 fc, jm of the robot's {} joints can (the accelerometer's bias through \
                 bias states; the others offline, with identify)",
                robot.n_joints()
            ),
        });
    }
    for p in params {
        p.check(robot)?;
    }
    if let Some(p) = params
        .iter()
        .find(|p| p.value_of(robot).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater))
    {
        return Err(Error::InvalidSetting {
            name: "estimated parameters",
            reason: format!(
                "{p} is {} in the robot: a parameter is estimated as its logarithm, so it \
                 must start > 0",
                p.value_of(robot)
            ),
        });
    }
    for (k, p) in params.iter().enumerate() {
        if params[..k].contains(p) {
            return Err(Error::InvalidSetting {
                name: "estimated parameters",
                reason: format!("{p} is given twice"),
            });
        }
    }
    Ok(())
}

/// Set the parameters of `robot` to $\theta = e^\varphi$ of the states `phi` where they
/// differ (in place).
fn set_parameters(robot: &mut Robot, params: &[PhysicalParameter], phi: &[f64]) -> Result<()> {
    for (p, &v) in params.iter().zip(phi) {
        let theta = v.exp();
        if p.value_of(robot) != theta {
            robot.set_joint_quantity(p.quantity, p.index, theta)?;
        }
    }
    Ok(())
}

impl ParameterSystem {
    /// `model` with the joint parameters `params` as states (errors name a parameter that
    /// is not a joint quantity of the robot, or one given twice).
    pub fn new(model: DiscreteRobot, params: Vec<PhysicalParameter>) -> Result<Self> {
        check_params(model.robot(), &params)?;
        Ok(Self { model, params })
    }

    /// The estimated parameters, in the order of their states.
    pub fn params(&self) -> &[PhysicalParameter] {
        &self.params
    }

    /// The discrete robot with the nominal parameters.
    pub fn model(&self) -> &DiscreteRobot {
        &self.model
    }
}

impl ParameterMeasurement {
    /// The measurement of `robot` on $(x, \theta)$ for the parameters `params`.
    pub fn new(robot: Robot, params: Vec<PhysicalParameter>) -> Result<Self> {
        check_params(&robot, &params)?;
        Ok(Self { robot, params })
    }
}

impl SystemModel for ParameterSystem {
    type Data = ParameterSystemData;
    fn new_data(&self) -> ParameterSystemData {
        let (nx, nw, p) = (
            self.model.robot().n_state(),
            self.model.robot().n_disturbance(),
            self.params.len(),
        );
        ParameterSystemData {
            model: self.model.clone(),
            d: self.model.new_data(),
            pd: self.model.new_parameter_data(p),
            fx: DMatrix::zeros(nx, nx),
            fw: DMatrix::zeros(nx, nw),
            fp: DMatrix::zeros(nx, p),
        }
    }
    fn nx(&self) -> usize {
        self.model.robot().n_state() + self.params.len()
    }
    fn nu(&self) -> usize {
        self.model.robot().n_input()
    }
    fn nw(&self) -> usize {
        self.model.robot().n_disturbance() + self.params.len()
    }
    fn state_name(&self, i: usize) -> String {
        match i.checked_sub(self.model.robot().n_state()) {
            None => self.model.robot().state_name(i),
            Some(k) => format!("ln {}", self.params[k]),
        }
    }
    fn state_limit(&self, i: usize) -> f64 {
        match i.checked_sub(self.model.robot().n_state()) {
            None => self.model.robot().state_limit(i),
            // ln θ: e^±50 spans every physical value of every joint quantity
            Some(_) => 50.0,
        }
    }
    fn input_name(&self, i: usize) -> String {
        self.model.robot().input_name(i)
    }
    fn noise_name(&self, i: usize) -> String {
        match i.checked_sub(self.model.robot().n_disturbance()) {
            None => self.model.robot().disturbance_name(i),
            Some(k) => format!("random walk of ln {}", self.params[k]),
        }
    }
    fn transition(
        &self, d: &mut ParameterSystemData, x: &[f64], u: &[f64], w: Option<&[f64]>,
        x_next: &mut [f64],
    ) -> Result<()> {
        let (n, nw) = (
            self.model.robot().n_state(),
            self.model.robot().n_disturbance(),
        );
        check_len("x", x, self.nx())?;
        check_len("x_next", x_next, self.nx())?;
        if let Some(w) = w {
            check_len("w", w, self.nw())?;
        }
        set_parameters(d.model.robot_mut(), &self.params, &x[n..])?;
        let (xr, wr) = (&x[..n], w.map(|w| &w[..nw]));
        d.model.step(&mut d.d, xr, u, wr, &mut x_next[..n])?;
        x_next[n..].copy_from_slice(&x[n..]);
        if let Some(w) = w {
            for (t, wt) in x_next[n..].iter_mut().zip(&w[nw..]) {
                *t += wt;
            }
        }
        Ok(())
    }
}

impl LinearizedSystemModel for ParameterSystem {
    fn transition_jacobians(
        &self, d: &mut ParameterSystemData, x: &[f64], u: &[f64], x_next: &mut [f64],
        a: &mut DMatrix<f64>, b: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        let (n, nw, p) = (
            self.model.robot().n_state(),
            self.model.robot().n_disturbance(),
            self.params.len(),
        );
        check_len("x", x, self.nx())?;
        check_len("x_next", x_next, self.nx())?;
        check_shape("A = ∂F/∂x", a, self.nx(), self.nx())?;
        if let Some(b) = b.as_deref() {
            check_shape("B = ∂F/∂w", b, self.nx(), self.nw())?;
        }
        set_parameters(d.model.robot_mut(), &self.params, &x[n..])?;
        let want_b = b.is_some();
        let ParameterSystemData {
            model,
            d: dd,
            pd,
            fx,
            fw,
            fp,
        } = d;
        model.step_parameter_jacobians(
            dd,
            pd,
            &self.params,
            &x[..n],
            u,
            None,
            &mut x_next[..n],
            fx,
            want_b.then_some(&mut *fw),
            fp,
        )?;
        x_next[n..].copy_from_slice(&x[n..]);
        a.fill(0.0);
        a.view_mut((0, 0), (n, n)).copy_from(fx);
        // ∂F/∂φ = ∂F/∂θ diag(θ)
        for (j, phi) in x[n..].iter().enumerate() {
            let theta = phi.exp();
            for r in 0..n {
                a[(r, n + j)] = fp[(r, j)] * theta;
            }
            a[(n + j, n + j)] = 1.0;
        }
        if let Some(b) = b {
            b.fill(0.0);
            b.view_mut((0, 0), (n, nw)).copy_from(fw);
            for i in 0..p {
                b[(n + i, nw + i)] = 1.0;
            }
        }
        Ok(())
    }
}

impl MeasurementModel for ParameterMeasurement {
    type Data = ParameterMeasurementData;
    fn new_data(&self) -> ParameterMeasurementData {
        let (nz, n, p) = (
            self.robot.n_measurement(),
            self.robot.n_state(),
            self.params.len(),
        );
        ParameterMeasurementData {
            robot: self.robot.clone(),
            d: self.robot.new_data(),
            hx: DMatrix::zeros(nz, n),
            hp: DMatrix::zeros(nz, p),
        }
    }
    fn nx(&self) -> usize {
        self.robot.n_state() + self.params.len()
    }
    fn nz(&self) -> usize {
        self.robot.n_measurement()
    }
    fn measurement_name(&self, i: usize) -> String {
        self.robot.measurement_name(i)
    }
    fn measure(
        &self, d: &mut ParameterMeasurementData, x: &[f64], u: &[f64], z: &mut [f64],
    ) -> Result<()> {
        let n = self.robot.n_state();
        check_len("x", x, self.nx())?;
        set_parameters(&mut d.robot, &self.params, &x[n..])?;
        Ok(d.robot.measurement(&mut d.d, &x[..n], u, z)?)
    }
}

impl LinearizedMeasurementModel for ParameterMeasurement {
    fn measure_jacobian(
        &self, d: &mut ParameterMeasurementData, x: &[f64], u: &[f64], z: &mut [f64],
        h: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (n, p) = (self.robot.n_state(), self.params.len());
        check_len("x", x, self.nx())?;
        check_shape("H = ∂h/∂x", h, self.nz(), self.nx())?;
        set_parameters(&mut d.robot, &self.params, &x[n..])?;
        let ParameterMeasurementData { robot, d, hx, hp } = d;
        robot.measurement_parameter_jacobian(d, &self.params, &x[..n], u, z, hx, hp)?;
        h.view_mut((0, 0), (self.nz(), n)).copy_from(hx);
        for j in 0..p {
            let theta = x[n + j].exp();
            for r in 0..self.nz() {
                h[(r, n + j)] = hp[(r, j)] * theta;
            }
        }
        Ok(())
    }
}
