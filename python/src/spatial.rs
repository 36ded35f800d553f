//! `flexrobot._core.SpatialTrajectory`: jerk-limited 3-D tool paths with a held tool
//! orientation, for six-axis robots (MODEL6.md).

use crate::convert::{mat, matrix_from, point, rows_of, Arr, Mat};
use crate::errors::*;
use crate::robot::PyRobot;
use crate::trajectory::{path_pymethods, settings};
use flexrobot::sim::{Plane, SpatialJointPath, SpatialTrajectory};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;

/// A tool orientation R_wt (3, 3), or MODEL6.md's tool-down orientation when None.
fn orientation(r: Option<Arr<'_>>) -> PyResult<Matrix3<f64>> {
    match r {
        None => Ok(SpatialTrajectory::model6_orientation()),
        Some(a) => Ok(Matrix3::from_iterator(
            matrix_from("orientation", &a, 3, 3)?.iter().copied(),
        )),
    }
}

/// A 3-D reference path of the tool centre point with the tool's orientation held.
#[pyclass(module = "flexrobot._core", name = "SpatialTrajectory", frozen)]
pub struct PySpatialTrajectory {
    pub(crate) traj: SpatialTrajectory,
}

impl PySpatialTrajectory {
    fn made(traj: flexrobot::Result<SpatialTrajectory>) -> PyResult<Self> {
        traj.map(|traj| Self { traj }).map_err(robot_err)
    }
}

path_pymethods! {
    PySpatialTrajectory, rows of 3 {
        /// Positions (M, 3), world x, y, z.
        position,
        /// Velocities (M, 3).
        velocity,
        /// Accelerations (M, 3).
        acceleration,
    },
    /// What the path is.
    description;

    /// MODEL6.md's path: the 0.40 × 0.30 m rectangle, then the circle of radius 0.15 m
    /// about its centre, in the plane tilted 30° about world x through (1.8, 0, 1.0) m,
    /// tool z pointing down.
    #[staticmethod]
    #[pyo3(signature = (ts=5e-4))]
    fn model6_path(ts: f64) -> PyResult<Self> {
        Self::made(SpatialTrajectory::model6_path(ts))
    }

    /// Rest-to-rest jerk-limited straight moves through `points` [(x, y, z), ...] with
    /// the tool held at `orientation` (3, 3) (default: tool z down, MODEL6.md's).
    #[staticmethod]
    #[pyo3(signature = (points, orientation=None, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn polyline(
        points: Arr<'_>, orientation: Option<Arr<'_>>, v_max: f64, a_max: f64, j_max: f64,
        rest: f64, ts: f64,
    ) -> PyResult<Self> {
        let (_, flat) = rows_of("points", &points, 3, false)?;
        let pts: Vec<[f64; 3]> = flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
        let r = self::orientation(orientation)?;
        Self::made(SpatialTrajectory::polyline(
            &pts,
            &r,
            &settings(v_max, a_max, j_max, rest, ts),
        ))
    }

    /// `turns` times round the circle of `radius` about `center` (x, y, z) in the plane
    /// through it tilted `tilt` rad about world x (0: the horizontal plane), one
    /// jerk-limited profile along the arc, the tool held at `orientation`.
    #[staticmethod]
    #[pyo3(signature = (center, radius, turns=1.0, tilt=0.0, orientation=None, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn circle(
        center: Vec<f64>, radius: f64, turns: f64, tilt: f64, orientation: Option<Arr<'_>>,
        v_max: f64, a_max: f64, j_max: f64, rest: f64, ts: f64,
    ) -> PyResult<Self> {
        let center = Vector3::from(point::<3>("center", &center)?);
        let plane = Plane::tilted_about_x(center, tilt).map_err(robot_err)?;
        let r = self::orientation(orientation)?;
        let s = settings(v_max, a_max, j_max, rest, ts);
        Self::made(SpatialTrajectory::circle(&plane, radius, turns, &r, &s))
    }

    /// The held tool orientation R_wt (3, 3).
    #[getter]
    fn orientation<'py>(&self, py: Python<'py>) -> Mat<'py> {
        mat(
            py,
            &nalgebra::DMatrix::from_iterator(3, 3, self.traj.orientation.iter().copied()),
        )
    }
    /// The smallest singular value of the robot's 6 × 6 tool Jacobian along the path
    /// (from the pose IK of every sample); raises if the path is out of reach or
    /// singular, naming the sample.
    fn sigma_min(&self, robot: &PyRobot) -> PyResult<f64> {
        let path = SpatialJointPath::new(&robot.robot, &self.traj, None).map_err(robot_err)?;
        Ok(path.sigma_min)
    }
    fn __repr__(&self) -> String {
        format!(
            "SpatialTrajectory({} samples, {})",
            self.traj.len(),
            self.traj.description
        )
    }
}
