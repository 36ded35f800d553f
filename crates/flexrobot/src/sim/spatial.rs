//! Reference paths in space: the tool centre point along a 3-D path with the tool's
//! orientation held constant (MODEL6.md "Path").
//!
//! A [`SpatialTrajectory`] is sampled at $T_s$ like a planar [`Trajectory`]: positions
//! $p$, velocities $\dot p$, accelerations $\ddot p$ and jerks $\dddot p$, each
//! `len() × 3` row-major in world axes (x, y, z), and one tool orientation $R_{wt}$.
//! It is built either by embedding a planar trajectory in a [`Plane`],
//! $p = o + u\,e_1 + v\,e_2$ with $(u, v)$ the planar trajectory's two columns (the map
//! is affine, so every derivative maps exactly by $(e_1, e_2)$), or directly from
//! jerk-limited moves along 3-D straight lines ([`SpatialTrajectory::polyline`]).
//!
//! Like [`Trajectory`], this knows no robot: the joint-space reference is
//! [`super::joint_path::SpatialJointPath`].
//!
//! ```
//! use flexrobot::sim::SpatialTrajectory;
//! let path = SpatialTrajectory::model6_path(5e-4).unwrap();
//! assert_eq!(path.position.len(), 3 * path.len());
//! // it starts and ends at rest at the rectangle's first corner
//! assert_eq!(path.p(0), path.p(path.len() - 1));
//! ```

use super::trajectory::{SCurve, Segment, Trajectory, TrajectorySettings};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

/// A plane in space: origin $o$ and orthonormal in-plane axes $e_1$, $e_2$; the point of
/// plane coordinates $(u, v)$ is $o + u\,e_1 + v\,e_2$ and the normal is $e_1 \times e_2$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    origin: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
}

/// How far from unit length and orthogonality (and a rotation from orthonormal) an
/// axis may be: a few thousand rounding errors, far below any deliberate tilt.
const ORTHONORMAL_TOL: f64 = 1e-9;

fn check_finite3(what: &str, v: &Vector3<f64>) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidSetting {
            name: "spatial trajectory",
            reason: format!("{what} ({}, {}, {}) is not finite", v.x, v.y, v.z),
        })
    }
}

/// Check that `r` is a rotation matrix: finite, $R^\top R = I$ and $\det R = +1$ to
/// [`ORTHONORMAL_TOL`].
pub(crate) fn check_rotation(r: &Matrix3<f64>) -> Result<()> {
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if !(err <= ORTHONORMAL_TOL && r.determinant() > 0.0) {
        return Err(Error::InvalidSetting {
            name: "tool orientation",
            reason: format!(
                "R_wt must be a rotation (R^T R = I, det R = +1); |R^T R - I| = {err:e}, det R = {}",
                r.determinant()
            ),
        });
    }
    Ok(())
}

impl Plane {
    /// The plane through `origin` spanned by `e1`, `e2`.
    ///
    /// Errors: [`Error::InvalidSetting`] unless all are finite, $|e_1| = |e_2| = 1$ and
    /// $e_1 \cdot e_2 = 0$ (to $10^{-9}$).
    pub fn new(origin: Vector3<f64>, e1: Vector3<f64>, e2: Vector3<f64>) -> Result<Self> {
        check_finite3("plane origin", &origin)?;
        check_finite3("plane axis e1", &e1)?;
        check_finite3("plane axis e2", &e2)?;
        let (n1, n2, c) = (e1.norm(), e2.norm(), e1.dot(&e2));
        if (n1 - 1.0).abs() > ORTHONORMAL_TOL
            || (n2 - 1.0).abs() > ORTHONORMAL_TOL
            || c.abs() > ORTHONORMAL_TOL
        {
            return Err(Error::InvalidSetting {
                name: "plane axes",
                reason: format!(
                    "e1 and e2 must be orthonormal; |e1| = {n1}, |e2| = {n2}, e1·e2 = {c:e}"
                ),
            });
        }
        Ok(Self { origin, e1, e2 })
    }

    /// The world x–y plane through `origin` rotated by `angle` (rad) about the world x
    /// axis: $e_1 = (1, 0, 0)$, $e_2 = (0, \cos\alpha, \sin\alpha)$, normal
    /// $(0, -\sin\alpha, \cos\alpha)$.
    ///
    /// ```
    /// use flexrobot::nalgebra::Vector3;
    /// use flexrobot::sim::Plane;
    /// let plane = Plane::tilted_about_x(Vector3::new(1.8, 0.0, 1.0), 0.5).unwrap();
    /// assert!((plane.normal() - Vector3::new(0.0, -0.5f64.sin(), 0.5f64.cos())).norm() < 1e-15);
    /// ```
    pub fn tilted_about_x(origin: Vector3<f64>, angle: f64) -> Result<Self> {
        if !angle.is_finite() {
            return Err(Error::InvalidSetting {
                name: "plane tilt",
                reason: format!("the angle must be finite, got {angle}"),
            });
        }
        let (s, c) = angle.sin_cos();
        Self::new(origin, Vector3::x(), Vector3::new(0.0, c, s))
    }

    /// The origin $o$.
    pub fn origin(&self) -> &Vector3<f64> {
        &self.origin
    }
    /// The first in-plane axis $e_1$ (the planar trajectory's first column).
    pub fn e1(&self) -> &Vector3<f64> {
        &self.e1
    }
    /// The second in-plane axis $e_2$ (the planar trajectory's second column).
    pub fn e2(&self) -> &Vector3<f64> {
        &self.e2
    }
    /// The unit normal $e_1 \times e_2$.
    pub fn normal(&self) -> Vector3<f64> {
        self.e1.cross(&self.e2)
    }
    /// The point $o + u\,e_1 + v\,e_2$.
    pub fn point(&self, u: f64, v: f64) -> Vector3<f64> {
        self.origin + u * self.e1 + v * self.e2
    }
    /// The vector $u\,e_1 + v\,e_2$ (a derivative of a planar motion, in space).
    pub fn direction(&self, u: f64, v: f64) -> Vector3<f64> {
        u * self.e1 + v * self.e2
    }
}

/// One continuous-time piece of a spatial polyline.
#[derive(Clone, Debug, PartialEq)]
enum Piece {
    Rest {
        p: Vector3<f64>,
        duration: f64,
    },
    Line {
        a: Vector3<f64>,
        e: Vector3<f64>,
        // boxed: a rest is 32 bytes, an S-curve ten times that
        profile: Box<SCurve>,
    },
}

impl Piece {
    fn duration(&self) -> f64 {
        match self {
            Piece::Rest { duration, .. } => *duration,
            Piece::Line { profile, .. } => profile.duration(),
        }
    }

    fn eval(&self, t: f64) -> [Vector3<f64>; 4] {
        match self {
            Piece::Rest { p, .. } => [*p, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()],
            Piece::Line { a, e, profile } => {
                let [s, sd, sdd, sddd] = profile.eval(t);
                [a + e * s, e * sd, e * sdd, e * sddd]
            }
        }
    }
}

/// Where the continuous trajectory comes from, for [`SpatialTrajectory::eval`].
#[derive(Clone, Debug, PartialEq)]
enum Source {
    Planar { plane: Plane, traj: Box<Trajectory> },
    Lines(Vec<(f64, Piece)>),
}

/// A sampled tool path in space with a constant tool orientation.
///
/// `position`, `velocity`, `acceleration`, `jerk` are `len() × 3` row-major (world x,
/// y, z); `t[k] = k T_s`; the tool frame's orientation is `orientation` ($R_{wt}$)
/// throughout, so its angular velocity and acceleration are zero.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialTrajectory {
    /// Sample time $T_s$ (s).
    pub ts: f64,
    /// Sample times (length M).
    pub t: Vec<f64>,
    /// $p$ (M × 3, m).
    pub position: Vec<f64>,
    /// $\dot p$ (M × 3, m/s).
    pub velocity: Vec<f64>,
    /// $\ddot p$ (M × 3, m/s²).
    pub acceleration: Vec<f64>,
    /// $\dddot p$ (M × 3, m/s³).
    pub jerk: Vec<f64>,
    /// The tool orientation $R_{wt}$ (tool axes in world axes), held constant.
    pub orientation: Matrix3<f64>,
    /// The points the trajectory stops at, in order.
    pub waypoints: Vec<[f64; 3]>,
    /// When each waypoint is reached, at rest (s).
    pub waypoint_times: Vec<f64>,
    /// What it is, for the data set's description.
    pub description: String,
    source: Source,
}

fn row(v: &[f64], k: usize) -> Vector3<f64> {
    Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2])
}

impl SpatialTrajectory {
    /// MODEL6.md's rectangle centre: 1.8 m in front of the base axis, 1.0 m above the
    /// base (m, world axes).
    pub const MODEL6_CENTRE: [f64; 3] = [1.8, 0.0, 1.0];
    /// Tilt of MODEL6.md's path plane about the world x axis: 30° (rad).
    pub const MODEL6_TILT: f64 = std::f64::consts::FRAC_PI_6;
    /// MODEL6.md's rectangle: 0.40 m along world x ($e_1$) by 0.30 m along the tilted
    /// in-plane axis $e_2$.
    pub const MODEL6_RECTANGLE: [f64; 2] = [0.40, 0.30];
    /// Radius of MODEL6.md's circle (m).
    pub const MODEL6_RADIUS: f64 = 0.15;

    /// MODEL6.md's tool orientation: tool z down (world −z), tool x along world −x, tool
    /// y along world y; $R_{wt} = R_y(\pi) = \operatorname{diag}(-1, 1, -1)$ (the
    /// orientation `scripts/design_six_axis.py` designed the robot for).
    pub fn model6_orientation() -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0))
    }

    /// MODEL6.md's path plane: [`Plane::tilted_about_x`] through
    /// [`Self::MODEL6_CENTRE`] by [`Self::MODEL6_TILT`].
    pub fn model6_plane() -> Plane {
        Plane::tilted_about_x(Vector3::from(Self::MODEL6_CENTRE), Self::MODEL6_TILT)
            .expect("MODEL6's plane is valid")
    }

    /// Where [`Self::model6_path`] starts and ends, at rest: the rectangle's corner
    /// $(-w/2, -h/2)$ in [`Self::model6_plane`] (world frame, m).
    pub fn model6_start() -> Vector3<f64> {
        let [w, h] = Self::MODEL6_RECTANGLE;
        Self::model6_plane().point(-w / 2.0, -h / 2.0)
    }

    /// MODEL6.md's path, sampled at `ts`, with [`JerkLimits::MODEL`](super::JerkLimits)
    /// (1 m/s, 10 m/s², 500 m/s³) and 0.2 s at rest at both ends.
    ///
    /// In the plane of [`Self::model6_plane`], plane coordinates $(u, v)$ about the
    /// rectangle's centre, $u$ along world x:
    /// 1. the rectangle $0.40 \times 0.30$ m counter-clockwise (about the normal
    ///    $e_1 \times e_2$) from its corner $(-0.20, -0.15)$, four rest-to-rest moves;
    /// 2. a rest-to-rest move from that corner to $(0.15, 0)$, the circle's start;
    /// 3. one full counter-clockwise turn of the circle of radius 0.15 m, one
    ///    jerk-limited rest-to-rest profile along its arc length (so "constant speed"
    ///    at $v_{\max}$ between its ramps, as [`Trajectory::circle`]);
    /// 4. a rest-to-rest move back to the start corner.
    ///
    /// MODEL6.md's "a full circle of radius 0.15 m through its centre" is read as a
    /// circle *centred on* the rectangle's centre (a circle through the centre would
    /// leave the rectangle and need another point to fix it); this is the circle the
    /// robot was designed for (`scripts/design_six_axis.py`). Its radius equals the
    /// rectangle's half-height, so it touches the long sides at $(0, \pm 0.15)$.
    /// The tool orientation is [`Self::model6_orientation`].
    pub fn model6_path(ts: f64) -> Result<Self> {
        let settings = TrajectorySettings {
            ts,
            ..TrajectorySettings::default()
        };
        let [w, h] = Self::MODEL6_RECTANGLE;
        let (hu, hv) = (w / 2.0, h / 2.0);
        let corner = [-hu, -hv];
        let segments = [
            Segment::Line { to: [hu, -hv] },
            Segment::Line { to: [hu, hv] },
            Segment::Line { to: [-hu, hv] },
            Segment::Line { to: corner },
            Segment::Line {
                to: [Self::MODEL6_RADIUS, 0.0],
            },
            Segment::Circle {
                center: [0.0, 0.0],
                turns: 1.0,
            },
            Segment::Line { to: corner },
        ];
        let planar = Trajectory::from_segments(corner, &segments, &settings)?;
        let mut tr = Self::in_plane(&planar, &Self::model6_plane(), &Self::model6_orientation())?;
        tr.description = format!(
            "MODEL6.md path: {w} x {h} m rectangle then a circle of radius {} m about its \
             centre ({}, {}, {}) m, in the plane tilted {}° about x, tool z down; {}",
            Self::MODEL6_RADIUS,
            Self::MODEL6_CENTRE[0],
            Self::MODEL6_CENTRE[1],
            Self::MODEL6_CENTRE[2],
            Self::MODEL6_TILT.to_degrees().round(),
            planar.description
        );
        Ok(tr)
    }

    /// The planar trajectory `traj` embedded in `plane`: its columns $(u, v)$ become
    /// $p = o + u\,e_1 + v\,e_2$ and each derivative $\dot p = \dot u\,e_1 + \dot v\,e_2$
    /// (exact: the map is affine). Samples and times are `traj`'s.
    ///
    /// Errors: [`Error::InvalidSetting`] if `orientation` is not a rotation.
    pub fn in_plane(traj: &Trajectory, plane: &Plane, orientation: &Matrix3<f64>) -> Result<Self> {
        check_rotation(orientation)?;
        let m = traj.len();
        let map = |v: &[f64], affine: bool| -> Vec<f64> {
            let mut out = Vec::with_capacity(3 * m);
            for k in 0..m {
                let (u, w) = (v[2 * k], v[2 * k + 1]);
                let p = if affine {
                    plane.point(u, w)
                } else {
                    plane.direction(u, w)
                };
                out.extend_from_slice(p.as_slice());
            }
            out
        };
        let to3 = |w: &[f64; 2]| -> [f64; 3] { plane.point(w[0], w[1]).into() };
        Ok(Self {
            ts: traj.ts,
            t: traj.t.clone(),
            position: map(&traj.position, true),
            velocity: map(&traj.velocity, false),
            acceleration: map(&traj.acceleration, false),
            jerk: map(&traj.jerk, false),
            orientation: *orientation,
            waypoints: traj.waypoints.iter().map(to3).collect(),
            waypoint_times: traj.waypoint_times.clone(),
            description: format!("{} in a plane", traj.description),
            source: Source::Planar {
                plane: *plane,
                traj: Box::new(traj.clone()),
            },
        })
    }

    /// Rest-to-rest jerk-limited moves along the straight lines through `points` (world
    /// x, y, z), stopping at each, the tool held at `orientation`, with `settings.rest`
    /// at rest before the first and after the last. Each move is an [`SCurve`] along
    /// its segment's unit direction $e$: $p = a + s(t)\,e$, so $|\dot p| \le v_{\max}$,
    /// $|\ddot p| \le a_{\max}$, $|\dddot p| \le j_{\max}$ exactly. Repeated
    /// consecutive points are skipped.
    ///
    /// ```
    /// use flexrobot::sim::SpatialTrajectory;
    /// let r = SpatialTrajectory::model6_orientation();
    /// let path = SpatialTrajectory::polyline(
    ///     &[[1.6, -0.1, 0.9], [1.9, 0.2, 1.1]], &r, &Default::default()).unwrap();
    /// assert_eq!(path.waypoints.len(), 2);
    /// ```
    ///
    /// Errors: [`Error::InvalidSetting`] for no points, a non-finite point, invalid
    /// settings or an `orientation` that is not a rotation.
    pub fn polyline(
        points: &[[f64; 3]], orientation: &Matrix3<f64>, settings: &TrajectorySettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_rotation(orientation)?;
        if points.is_empty() {
            return Err(Error::InvalidSetting {
                name: "waypoints",
                reason: "need at least one point".into(),
            });
        }
        for (i, p) in points.iter().enumerate() {
            check_finite3(&format!("waypoint {i}"), &Vector3::from(*p))?;
        }
        let first = Vector3::from(points[0]);
        let mut pieces = vec![Piece::Rest {
            p: first,
            duration: settings.rest,
        }];
        let mut t = settings.rest;
        let (mut times, mut kept) = (vec![t], vec![points[0]]);
        for w in points.windows(2) {
            let (a, b) = (Vector3::from(w[0]), Vector3::from(w[1]));
            let l = (b - a).norm();
            if l == 0.0 {
                continue;
            }
            let profile = SCurve::new(l, &settings.limits)?;
            t += profile.duration();
            times.push(t);
            kept.push(w[1]);
            pieces.push(Piece::Line {
                a,
                e: (b - a) / l,
                profile: Box::new(profile),
            });
        }
        pieces.push(Piece::Rest {
            p: Vector3::from(*kept.last().expect("at least one point")),
            duration: settings.rest,
        });
        let mut start = 0.0;
        let pieces: Vec<(f64, Piece)> = pieces
            .into_iter()
            .map(|p| {
                let s = start;
                start += p.duration();
                (s, p)
            })
            .collect();
        let description = format!(
            "3-D polyline through {} points, {}",
            kept.len(),
            settings.describe()
        );
        let mut tr = Self {
            ts: settings.ts,
            t: Vec::new(),
            position: Vec::new(),
            velocity: Vec::new(),
            acceleration: Vec::new(),
            jerk: Vec::new(),
            orientation: *orientation,
            waypoints: kept,
            waypoint_times: times,
            description,
            source: Source::Lines(pieces),
        };
        // the same sample count as a planar trajectory of the same duration
        let m = super::checked_samples(
            "trajectory",
            (start / settings.ts - 1e-9).ceil().max(0.0) + 1.0,
            start,
            settings.ts,
        )?;
        for k in 0..m {
            let t = k as f64 * settings.ts;
            let [p, v, a, j] = tr.eval(t);
            super::trajectory::check_sample(t, p.iter().chain(&v).chain(&a).chain(&j))?;
            tr.t.push(t);
            tr.position.extend_from_slice(p.as_slice());
            tr.velocity.extend_from_slice(v.as_slice());
            tr.acceleration.extend_from_slice(a.as_slice());
            tr.jerk.extend_from_slice(j.as_slice());
        }
        Ok(tr)
    }

    /// `turns` times counter-clockwise (about `plane.normal()`) round the circle of
    /// `radius` about `plane.origin()`, from `origin + radius e1`, the tool held at
    /// `orientation`: [`Trajectory::circle`] embedded in `plane`. The limits hold for the
    /// tangential motion; the centripetal acceleration $v^2/r$ comes on top.
    pub fn circle(
        plane: &Plane, radius: f64, turns: f64, orientation: &Matrix3<f64>,
        settings: &TrajectorySettings,
    ) -> Result<Self> {
        let planar = Trajectory::circle([0.0, 0.0], radius, turns, settings)?;
        let mut tr = Self::in_plane(&planar, plane, orientation)?;
        let o = plane.origin();
        let n = plane.normal();
        tr.description = format!(
            "circle centre ({}, {}, {}) normal ({:.6}, {:.6}, {:.6}) radius {} m, {} turns, Ts {} s",
            o.x, o.y, o.z, n.x, n.y, n.z, radius, turns, settings.ts
        );
        Ok(tr)
    }

    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Check that the public fields fit together — M sample times, M × 3 positions and
    /// derivatives, all finite, a proper rotation as the orientation — as the builders
    /// make them; the consumers ([`super::SpatialJointPath::new`],
    /// [`super::Reference::spatial`]) call it, so that a trajectory edited by hand gets a
    /// named error, not an index out of bounds.
    pub fn validate(&self) -> Result<()> {
        let m = self.t.len();
        if m == 0 {
            return Err(Error::DimensionMismatch {
                what: "spatial trajectory t",
                expected: "at least one sample".into(),
                got: "none".into(),
            });
        }
        for (what, v) in [
            ("spatial trajectory position", &self.position),
            ("spatial trajectory velocity", &self.velocity),
            ("spatial trajectory acceleration", &self.acceleration),
            ("spatial trajectory jerk", &self.jerk),
        ] {
            if v.len() != 3 * m {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: format!("3 × {m} = {} entries (M × 3 for M = {m} samples)", 3 * m),
                    got: format!("{} entries", v.len()),
                });
            }
            ekf::check::check_finite(what, v)?;
        }
        ekf::check::check_finite("spatial trajectory t", &self.t)?;
        let r = &self.orientation;
        let err = (r.transpose() * r - Matrix3::identity()).norm();
        if !(err <= 1e-9 && r.determinant() > 0.0) {
            return Err(Error::InvalidParameter {
                name: "spatial trajectory orientation ‖RᵀR − I‖".into(),
                value: err,
                reason: "must be a proper rotation matrix (RᵀR = I, det R = +1)",
            });
        }
        Ok(())
    }

    /// Whether there are no samples (never, for a built trajectory).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Duration of the continuous trajectory (s); the last sample is at or after it.
    pub fn duration(&self) -> f64 {
        match &self.source {
            Source::Planar { traj, .. } => traj.duration(),
            Source::Lines(pieces) => pieces.last().map_or(0.0, |(s, p)| s + p.duration()),
        }
    }

    /// The plane the trajectory was embedded in, if it was built from a planar one.
    pub fn plane(&self) -> Option<&Plane> {
        match &self.source {
            Source::Planar { plane, .. } => Some(plane),
            Source::Lines(_) => None,
        }
    }

    /// $p$ of sample `k`.
    pub fn p(&self, k: usize) -> Vector3<f64> {
        row(&self.position, k)
    }
    /// $\dot p$ of sample `k`.
    pub fn v(&self, k: usize) -> Vector3<f64> {
        row(&self.velocity, k)
    }
    /// $\ddot p$ of sample `k`.
    pub fn a(&self, k: usize) -> Vector3<f64> {
        row(&self.acceleration, k)
    }

    /// The continuous trajectory at time `t`: $(p, \dot p, \ddot p, \dddot p)$; at rest
    /// at its first point before 0 and at its last after the end.
    pub fn eval(&self, t: f64) -> [Vector3<f64>; 4] {
        match &self.source {
            Source::Planar { plane, traj } => {
                let [p, v, a, j] = traj.eval(t);
                [
                    plane.point(p[0], p[1]),
                    plane.direction(v[0], v[1]),
                    plane.direction(a[0], a[1]),
                    plane.direction(j[0], j[1]),
                ]
            }
            Source::Lines(pieces) => {
                let i = pieces.iter().rposition(|(s, _)| t >= *s).unwrap_or(0);
                let (s, piece) = &pieces[i];
                piece.eval(t - s)
            }
        }
    }
}
