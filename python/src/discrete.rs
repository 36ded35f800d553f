//! `flexrobot._core.DiscreteModel`: a robot discretised by Euler or RK4 with sub-steps,
//! its step, exact Jacobians and the process noise of (4.2); and the discretisation
//! study.

use crate::convert::{
    map_rows_matrix, map_rows_one, matrix_from, parse_scheme, scheme_name, state_inputs, Arr, Int,
    Out, Shape,
};
use crate::errors::{robot_err, ParameterError};
use crate::fields::{dict_list, py_dict, sequence_items};
use crate::robot::{with_jacobians, PyRobot};
use flexrobot::{DiscreteData, DiscreteRobot, Discretization};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// A robot discretised with a scheme (Euler or RK4), a sample time and sub-steps.
#[pyclass(module = "flexrobot._core", name = "DiscreteModel", frozen)]
pub struct PyDiscreteModel {
    model: DiscreteRobot,
}

impl PyDiscreteModel {
    fn data(&self) -> DiscreteData {
        self.model.new_data()
    }
}

#[pymethods]
impl PyDiscreteModel {
    /// `DiscreteModel(robot, scheme="rk4", ts=5e-4, substeps=1)`.
    #[new]
    #[pyo3(signature = (robot, scheme="rk4", ts=5e-4, substeps=Int::new(1)))]
    fn new(robot: &PyRobot, scheme: &str, ts: f64, substeps: Int<usize>) -> PyResult<Self> {
        let substeps = substeps.get("substeps")?;
        let disc = Discretization::new(parse_scheme(scheme)?, ts, substeps).map_err(robot_err)?;
        let model = DiscreteRobot::new(robot.robot.clone(), disc).map_err(robot_err)?;
        Ok(Self { model })
    }

    /// The continuous robot.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            robot: self.model.robot().clone(),
        }
    }
    /// "euler" or "rk4".
    #[getter]
    fn scheme(&self) -> &'static str {
        scheme_name(self.model.discretization().scheme)
    }
    /// Sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.model.discretization().ts
    }
    /// Sub-steps per sample.
    #[getter]
    fn substeps(&self) -> usize {
        self.model.discretization().substeps
    }

    /// One sample x_{k+1} = F(x_k, u_k, w_k): x (4N,) or (M, 4N) → same shape.
    #[pyo3(signature = (x, u, w=None))]
    fn step<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>, w: Option<Arr<'py>>,
    ) -> PyResult<Out<'py>> {
        let m = &self.model;
        let inputs = state_inputs(m.robot(), &x, &u, w.as_ref())?;
        let shape = Shape::Vector(m.robot().n_state());
        map_rows_one(py, &inputs, shape, self.data(), |d, i, o| {
            m.step(d, &i[0], &i[1], i.get(2).map(|w| w.as_slice()), o.vec(0))
        })
    }

    /// One sample with its exact Jacobians: (x_next, A = ∂F/∂x (…, 4N, 4N),
    /// B = ∂F/∂w (…, 4N, 2N)); ∂F/∂u is B[..., N:].
    #[pyo3(signature = (x, u, w=None))]
    fn step_jacobians<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>, w: Option<Arr<'py>>,
    ) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
        let m = &self.model;
        let inputs = state_inputs(m.robot(), &x, &u, w.as_ref())?;
        with_jacobians(py, &inputs, m.robot(), self.data(), |d, i, x_next, a, b| {
            let w = i.get(2).map(|w| w.as_slice());
            m.step_jacobians(d, &i[0], &i[1], w, x_next, a, Some(b))
        })
    }

    /// Discrete process noise of torque disturbances (4.2): Q = B(x) Qv B(x)ᵀ, with Qv the
    /// (2N, 2N) covariance of w = (va, vm). x (4N,) or (M, 4N) → (…, 4N, 4N).
    fn process_noise<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>, qv: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let m = &self.model;
        let (nx, nw) = (m.robot().n_state(), m.robot().n_disturbance());
        let qv = matrix_from("Qv", &qv, nw, nw)?;
        let inputs = state_inputs(m.robot(), &x, &u, None)?;
        map_rows_matrix(py, &inputs, (nx, nx), self.data(), |d, i, q| {
            m.process_noise(d, &i[0], &i[1], &qv, q)
        })
    }

    fn __repr__(&self) -> String {
        let d = self.model.discretization();
        format!(
            "DiscreteModel(scheme={:?}, ts={}, substeps={})",
            scheme_name(d.scheme),
            d.ts,
            d.substeps
        )
    }
}

/// The discretisation study: one-sample error against a fine RK4 reference and
/// stability, for every sample time (`ts`: one or a sequence) and (scheme, substeps)
/// variant (each any pair, e.g. `("rk4", 2)` or `["euler", 1]`). Returns a list of
/// dicts; `variants=None` uses the default set.
#[pyfunction]
#[pyo3(signature = (robot, ts, variants=None, seed=Int::new(0)))]
pub(crate) fn discretisation_study<'py>(
    py: Python<'py>, robot: &PyRobot, ts: &Bound<'py, PyAny>, variants: Option<&Bound<'py, PyAny>>,
    seed: Int<u64>,
) -> PyResult<Bound<'py, PyList>> {
    let seed = seed.get("seed")?;
    let ts: Vec<f64> = match ts.extract::<f64>() {
        Ok(one) => vec![one],
        Err(_) => sequence_items("ts", ts)?
            .iter()
            .enumerate()
            .map(|(i, t)| {
                t.extract()
                    .map_err(|_| ParameterError(format!("ts[{i}] must be a number, got {t}")))
            })
            .collect::<PyResult<_>>()?,
    };
    let variants = match variants {
        None => flexrobot::study::default_variants(),
        Some(v) => sequence_items("variants", v)?
            .iter()
            .enumerate()
            .map(|(i, pair)| {
                let name = format!("variants[{i}]");
                let bad = || {
                    ParameterError(format!(
                        "{name} must be a pair (scheme, substeps), got {pair}"
                    ))
                };
                let pair = sequence_items(&name, pair)?;
                let [scheme, substeps] = pair.as_slice() else {
                    return Err(bad());
                };
                let scheme: String = scheme.extract().map_err(|_| bad())?;
                let substeps: Int<usize> = substeps.extract().map_err(|_| bad())?;
                Ok((
                    parse_scheme(&scheme)?,
                    substeps.get(&format!("{name}'s substeps"))?,
                ))
            })
            .collect::<PyResult<Vec<_>>>()?,
    };
    let r = &robot.robot;
    let rows = py
        .detach(|| flexrobot::study::discretisation_study(r, &ts, &variants, seed))
        .map_err(robot_err)?;
    dict_list(py, rows, |row| {
        py_dict!(py, {
            "scheme" => scheme_name(row.scheme),
            "substeps" => row.substeps,
            "ts" => row.ts,
            "evaluations" => row.evaluations,
            "tool_error" => row.tool_error,
            "state_error" => row.state_error,
            "spectral_radius" => row.spectral_radius,
            "stable" => row.stable,
        })
    })
}
