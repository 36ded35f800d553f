//! `flexrobot._core.Excitation`: multisine joint references for identification
//! (`flexrobot::sim::excitation`), simulated like a trajectory.

use crate::convert::{point, rows_array, Int, Mat};
use crate::errors::*;
use crate::robot::PyRobot;
use flexrobot::sim::{default_center, multisine, Excitation, JointLimits, MultisineSettings};
use numpy::PyArray1;
use pyo3::prelude::*;

/// A multisine excitation of a robot's joints within joint and torque limits.
#[pyclass(module = "flexrobot._core", name = "Excitation", frozen)]
pub struct PyExcitation {
    pub(crate) e: Excitation,
}

/// `Excitation`'s `#[pymethods]` block: its items, then one (M, N) getter per field of
/// its joint reference named in `joint rows { … }`. A macro writes the whole block
/// because pyo3 expands no macro inside a `#[pymethods]` block.
macro_rules! excitation_pymethods {
    (joint rows { $( $(#[doc = $doc:tt])* $field:ident, )* } $($item:tt)*) => {
        #[pymethods]
        impl PyExcitation {
            $(
                $(#[doc = $doc])*
                #[getter]
                fn $field<'py>(&self, py: Python<'py>) -> Mat<'py> {
                    let j = &self.e.reference.joint;
                    rows_array(py, j.$field.clone(), j.n_joints)
                }
            )*

            $($item)*
        }
    };
}

excitation_pymethods! {
    joint rows {
        /// Joint angles q (M, N).
        q,
        /// Joint rates q̇ (M, N).
        qd,
        /// Joint accelerations q̈ (M, N).
        qdd,
    }

    /// See `flexrobot.multisine_excitation` for the friendly signature.
    #[staticmethod]
    #[pyo3(signature = (robot, amplitude, center=None, base_frequency=0.2, harmonics=Int::new(3), periods=Int::new(1), ramp=0.5, ts=5e-4, seed=Int::new(0), position_limits=None, velocity_limits=None, torque_limits=None))]
    #[allow(clippy::too_many_arguments)]
    fn multisine(
        robot: &PyRobot, amplitude: Vec<f64>, center: Option<Vec<f64>>, base_frequency: f64,
        harmonics: Int<usize>, periods: Int<usize>, ramp: f64, ts: f64, seed: Int<u64>,
        position_limits: Option<Vec<Vec<f64>>>, velocity_limits: Option<Vec<f64>>,
        torque_limits: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let harmonics = harmonics.get("harmonics")?;
        let periods = periods.get("periods")?;
        let seed = seed.get("seed")?;
        let r = &robot.robot;
        let center = match center {
            Some(c) => c,
            None => default_center(r).map_err(robot_err)?,
        };
        let settings = MultisineSettings {
            center,
            amplitude,
            base_frequency,
            harmonics_per_joint: harmonics,
            periods,
            ramp,
            ts,
            seed,
        };
        let position = position_limits
            .map(|rows| {
                rows.iter()
                    .enumerate()
                    .map(|(i, r)| point(&format!("position_limits[{i}]"), r).map(|[lo, hi]| (lo, hi)))
                    .collect::<PyResult<Vec<_>>>()
            })
            .transpose()?;
        let limits = JointLimits {
            position,
            velocity: velocity_limits,
            torque: torque_limits,
        };
        let e = multisine(r, &settings, &limits).map_err(robot_err)?;
        Ok(Self { e })
    }

    /// Sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.e.reference.ts
    }
    /// Sample times (M,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.e.reference.t)
    }
    /// The tool positions along it (M, n_task).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Mat<'py> {
        let p = &self.e.reference.p_ref;
        rows_array(py, p.data.clone(), p.cols)
    }
    /// The factor the amplitudes were scaled by to meet the limits (1: none).
    #[getter]
    fn scale(&self) -> f64 {
        self.e.scale
    }
    /// The largest |q̇| per joint (rad/s).
    #[getter]
    fn peak_velocity(&self) -> Vec<f64> {
        self.e.peak_velocity.clone()
    }
    /// The largest torque the reference needs per joint (Nm, arm side).
    #[getter]
    fn peak_torque(&self) -> Vec<f64> {
        self.e.peak_torque.clone()
    }
    /// What it is.
    #[getter]
    fn description(&self) -> String {
        self.e.reference.description.clone()
    }
    fn __len__(&self) -> usize {
        self.e.reference.t.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "Excitation({} samples, scale {:.3})",
            self.e.reference.t.len(),
            self.e.scale
        )
    }
}
