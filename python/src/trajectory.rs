//! `flexrobot._core.Trajectory`: jerk-limited tool paths in the task plane, and the
//! inverse kinematics of task-space points.

use crate::convert::{array, fmt_shape, point, rows_of, Arr, Int, Out};
use crate::errors::*;
use crate::robot::PyRobot;
use flexrobot::sim::{
    check_reachable, inverse_kinematics_path, random_moves, JerkLimits, Trajectory,
    TrajectorySettings,
};
use pyo3::prelude::*;

/// The settings of a path from its keyword arguments (those of `Trajectory`'s and
/// `SpatialTrajectory`'s constructors alike).
pub(crate) fn settings(
    v_max: f64, a_max: f64, j_max: f64, rest: f64, ts: f64,
) -> TrajectorySettings {
    TrajectorySettings {
        limits: JerkLimits {
            v_max,
            a_max,
            j_max,
        },
        rest,
        ts,
    }
}

/// The `#[pymethods]` block of a path class (`Trajectory`, `SpatialTrajectory`, each a
/// core path in `self.traj`): the class's own items, then the getters the two share —
/// `ts`, `t`, `description`, `duration`, `len()` — and one `(M, cols)` array per field of
/// rows of `cols` values named in `rows of cols { … }`. A macro writes the whole block
/// because pyo3 expands no macro inside a `#[pymethods]` block.
macro_rules! path_pymethods {
    (
        $class:ident, rows of $cols:literal { $( $(#[doc = $rows_doc:tt])* $rows:ident, )* },
        $(#[doc = $description_doc:tt])* description;
        $($item:tt)*
    ) => {
        #[::pyo3::pymethods]
        impl $class {
            $($item)*

            /// Sample time (s).
            #[getter]
            fn ts(&self) -> f64 {
                self.traj.ts
            }
            /// Sample times (M,).
            #[getter]
            fn t<'py>(
                &self, py: ::pyo3::Python<'py>,
            ) -> ::pyo3::Bound<'py, ::numpy::PyArray1<f64>> {
                ::numpy::PyArray1::from_slice(py, &self.traj.t)
            }
            $(
                $(#[doc = $rows_doc])*
                #[getter]
                fn $rows<'py>(&self, py: ::pyo3::Python<'py>) -> $crate::convert::Mat<'py> {
                    $crate::convert::rows_array(py, self.traj.$rows.clone(), $cols)
                }
            )*
            $(#[doc = $description_doc])*
            #[getter]
            fn description(&self) -> String {
                self.traj.description.clone()
            }
            /// Duration (s).
            #[getter]
            fn duration(&self) -> f64 {
                self.traj.duration()
            }
            fn __len__(&self) -> usize {
                self.traj.len()
            }
        }
    };
}
pub(crate) use path_pymethods;

/// A sampled reference trajectory of the tool in the (x, z) plane.
#[pyclass(module = "flexrobot._core", name = "Trajectory", frozen)]
pub struct PyTrajectory {
    pub(crate) traj: Trajectory,
}

impl PyTrajectory {
    /// The trajectory the core made, or its error as the fitting exception.
    fn made(traj: flexrobot::Result<Trajectory>) -> PyResult<Self> {
        traj.map(|traj| Self { traj }).map_err(robot_err)
    }
}

path_pymethods! {
    PyTrajectory, rows of 2 {
        /// Positions (M, 2): x, z.
        position,
        /// Velocities (M, 2).
        velocity,
        /// Accelerations (M, 2).
        acceleration,
        /// Jerks (M, 2).
        jerk,
    },
    /// What the trajectory is.
    description;

    /// MODEL.md's reference polygon (the paper's Figure 3.1), clockwise, stopping at
    /// every corner, 0.2 s at rest at each end.
    #[staticmethod]
    #[pyo3(signature = (ts=5e-4))]
    fn reference_path(ts: f64) -> PyResult<Self> {
        Self::made(Trajectory::reference_path(ts))
    }

    /// Rest-to-rest jerk-limited moves through `waypoints` [(x, z), ...], stopping at each.
    #[staticmethod]
    #[pyo3(signature = (waypoints, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    fn polyline(
        waypoints: Arr<'_>, v_max: f64, a_max: f64, j_max: f64, rest: f64, ts: f64,
    ) -> PyResult<Self> {
        let (_, flat) = rows_of("waypoints", &waypoints, 2, false)?;
        let points: Vec<[f64; 2]> = flat.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
        let s = settings(v_max, a_max, j_max, rest, ts);
        Self::made(Trajectory::polyline(&points, &s))
    }

    /// `turns` times around a circle, one jerk-limited profile along the arc.
    #[staticmethod]
    #[pyo3(signature = (center, radius, turns=1.0, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn circle(
        center: Vec<f64>, radius: f64, turns: f64, v_max: f64, a_max: f64, j_max: f64, rest: f64,
        ts: f64,
    ) -> PyResult<Self> {
        let center = point("center", &center)?;
        let s = settings(v_max, a_max, j_max, rest, ts);
        Self::made(Trajectory::circle(center, radius, turns, &s))
    }

    /// Gerono's figure-eight about `center`.
    #[staticmethod]
    #[pyo3(signature = (center, half_width, height, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn figure_eight(
        center: Vec<f64>, half_width: f64, height: f64, v_max: f64, a_max: f64, j_max: f64,
        rest: f64, ts: f64,
    ) -> PyResult<Self> {
        let center = point("center", &center)?;
        let s = settings(v_max, a_max, j_max, rest, ts);
        Self::made(Trajectory::figure_eight(center, half_width, height, &s))
    }

    /// `n_moves` seeded random point-to-point moves inside the box lo–hi (x, z).
    #[staticmethod]
    #[pyo3(signature = (robot, lo, hi, n_moves, seed=Int::new(0), v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn random_moves(
        robot: &PyRobot, lo: Vec<f64>, hi: Vec<f64>, n_moves: Int<usize>, seed: Int<u64>,
        v_max: f64, a_max: f64, j_max: f64, rest: f64, ts: f64,
    ) -> PyResult<Self> {
        let n_moves = n_moves.get("n_moves")?;
        let seed = seed.get("seed")?;
        let s = settings(v_max, a_max, j_max, rest, ts);
        Self::made(random_moves(
            &robot.robot,
            point("lo", &lo)?,
            point("hi", &hi)?,
            n_moves,
            &s,
            seed,
        ))
    }

    /// The corners [(x, z), ...].
    #[getter]
    fn waypoints(&self) -> Vec<(f64, f64)> {
        self.traj.waypoints.iter().map(|p| (p[0], p[1])).collect()
    }
    /// Times at which each corner is reached.
    #[getter]
    fn waypoint_times(&self) -> Vec<f64> {
        self.traj.waypoint_times.clone()
    }
    /// Raise if any sample is out of reach of `robot`, naming it.
    fn check_reachable(&self, robot: &PyRobot) -> PyResult<()> {
        check_reachable(&robot.robot, &self.traj).map_err(robot_err)
    }
    fn __repr__(&self) -> String {
        format!(
            "Trajectory({:?}, samples={})",
            self.traj.description,
            self.traj.len()
        )
    }
}

/// Inverse kinematics of the tool positions p (2,) or (M, 2) (x, z): arm angles (…, N),
/// by `flexrobot::sim::inverse_kinematics_path` with the GIL released (the error names
/// the failing point).
#[pyfunction]
pub(crate) fn inverse_kinematics_xz<'py>(
    py: Python<'py>, robot: &PyRobot, p: Arr<'py>,
) -> PyResult<Out<'py>> {
    let v = p.view("p")?;
    let n = robot.robot.n_joints();
    let points: Vec<[f64; 2]> = match v.shape() {
        [2] => vec![[v[[0]], v[[1]]]],
        [m, 2] => (0..*m).map(|k| [v[[k, 0]], v[[k, 1]]]).collect(),
        s => {
            return Err(ShapeError(format!(
                "p has shape {}, expected (2,) or (M, 2)",
                fmt_shape(s)
            )))
        }
    };
    let shape: Vec<usize> = match v.shape() {
        [_] => vec![n],
        _ => vec![points.len(), n],
    };
    let r = &robot.robot;
    let q = py
        .detach(|| inverse_kinematics_path(r, &points, None))
        .map_err(robot_err)?;
    array(py, &shape, q)
}
