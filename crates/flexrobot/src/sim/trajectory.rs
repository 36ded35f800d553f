//! Reference trajectories in the task plane (x, z): jerk-limited rest-to-rest moves
//! along a polyline (MODEL.md's reference path), a circle, a figure-eight and seeded
//! random point-to-point moves.
//!
//! Every trajectory is a continuous-time function of $t$ ([`Trajectory::eval`]) sampled at
//! $T_s$: positions $p$, velocities $\dot p$, accelerations $\ddot p$ and jerks
//! $\dddot p$, each `len() × 2` row-major with columns (x, z).
//!
//! Trajectories are pure task-space objects: nothing here knows of a robot. Whether a
//! robot can follow one, and its joint-space reference, are in [`super::joint_path`].

use crate::error::{Error, Result};
use crate::params::{check_fields, check_non_negative, check_positive};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Limits of a jerk-limited move: speed, acceleration and jerk along the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JerkLimits {
    /// Maximum speed $v_{\max}$ (m/s), > 0.
    pub v_max: f64,
    /// Maximum acceleration $a_{\max}$ (m/s²), > 0.
    pub a_max: f64,
    /// Maximum jerk $j_{\max}$ (m/s³), > 0.
    pub j_max: f64,
}

impl JerkLimits {
    /// MODEL.md's reference path: 1.0 m/s, 10 m/s², 500 m/s³.
    pub const MODEL: JerkLimits = JerkLimits {
        v_max: 1.0,
        a_max: 10.0,
        j_max: 500.0,
    };

    /// Check every limit is finite and > 0.
    pub fn validate(&self) -> Result<()> {
        check_fields!(check_positive(self, "trajectory limit": v_max, a_max, j_max))
    }
}

impl Default for JerkLimits {
    fn default() -> Self {
        Self::MODEL
    }
}

/// How a trajectory is timed and sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectorySettings {
    /// Limits of each move (default [`JerkLimits::MODEL`]).
    pub limits: JerkLimits,
    /// Time at rest before the first and after the last move (s, default 0.2).
    pub rest: f64,
    /// Sample time $T_s$ (s, default 0.5 ms).
    pub ts: f64,
}

impl Default for TrajectorySettings {
    fn default() -> Self {
        Self {
            limits: JerkLimits::MODEL,
            rest: 0.2,
            ts: 5e-4,
        }
    }
}

impl TrajectorySettings {
    /// The limits, rest and sample time in words, for a trajectory's description.
    pub fn describe(&self) -> String {
        let l = &self.limits;
        format!(
            "v_max {} m/s, a_max {} m/s², j_max {} m/s³, rest {} s, Ts {} s",
            l.v_max, l.a_max, l.j_max, self.rest, self.ts
        )
    }

    /// Check the limits, $T_s > 0$ and rest ≥ 0.
    pub fn validate(&self) -> Result<()> {
        self.limits.validate()?;
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(Error::InvalidSetting {
                name: "ts",
                reason: format!("sample time must be finite and > 0, got {}", self.ts),
            });
        }
        if !(self.rest.is_finite() && self.rest >= 0.0) {
            return Err(Error::InvalidSetting {
                name: "rest",
                reason: format!("rest time must be finite and >= 0, got {}", self.rest),
            });
        }
        Ok(())
    }
}

/// A jerk-limited rest-to-rest profile $s(t)$ from 0 to `length` (the 7-phase S-curve).
///
/// Phases of jerk $+j, 0, -j, 0, -j, 0, +j$ with durations
/// $T_j, T_{ca}, T_j, T_v, T_j, T_{ca}, T_j$. If the segment is too short to reach
/// $v_{\max}$ the cruise phase vanishes ($T_v = 0$) and the peak speed solves
/// $v_p^2/a_{\max} + v_p a_{\max}/j_{\max} = L$; if it is shorter still, the constant
/// acceleration phases vanish too ($T_{ca} = 0$, $T_j = (L/2j)^{1/3}$).
#[derive(Clone, Debug, PartialEq)]
pub struct SCurve {
    length: f64,
    jerk: f64,
    /// Phase start times (8 entries: the last is the end).
    t0: [f64; 8],
    /// State $(s, \dot s, \ddot s)$ at each phase start.
    s0: [[f64; 3]; 8],
}

const JERK_SIGN: [f64; 7] = [1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0];

impl SCurve {
    /// The time-optimal jerk-limited profile over `length` ≥ 0.
    pub fn new(length: f64, limits: &JerkLimits) -> Result<Self> {
        limits.validate()?;
        check_non_negative(&[("segment length", length)])?;
        let (v, a, j) = (limits.v_max, limits.a_max, limits.j_max);
        // peak acceleration and jerk time if v_max is reached
        let (mut ap, mut tj) = if a * a / j <= v {
            (a, a / j)
        } else {
            ((v * j).sqrt(), (v / j).sqrt())
        };
        let ta = v / ap + tj;
        let (vp, tv) = if length == 0.0 {
            (0.0, 0.0)
        } else if v * ta <= length {
            (v, (length - v * ta) / v)
        } else {
            let c = a * a / j;
            let vq = 0.5 * (-c + (c * c + 4.0 * a * length).sqrt());
            if vq >= c {
                ap = a;
                tj = a / j;
                (vq, 0.0)
            } else {
                tj = (length / (2.0 * j)).cbrt();
                ap = j * tj;
                (j * tj * tj, 0.0)
            }
        };
        let (tj, tca) = if length == 0.0 {
            (0.0, 0.0)
        } else {
            (tj, (vp / ap - tj).max(0.0))
        };
        let dur = [tj, tca, tj, tv, tj, tca, tj];
        let mut t0 = [0.0; 8];
        let mut s0 = [[0.0; 3]; 8];
        for i in 0..7 {
            t0[i + 1] = t0[i] + dur[i];
            s0[i + 1] = advance(s0[i], JERK_SIGN[i] * j, dur[i]);
        }
        Ok(Self {
            length,
            jerk: j,
            t0,
            s0,
        })
    }

    /// Duration of the move (s).
    pub fn duration(&self) -> f64 {
        self.t0[7]
    }

    /// Segment length L.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// $(s, \dot s, \ddot s, \dddot s)$ at time `t` (clamped to the move: at rest before
    /// 0 and at L after the end).
    pub fn eval(&self, t: f64) -> [f64; 4] {
        if t <= 0.0 {
            return [0.0; 4];
        }
        if t >= self.t0[7] {
            return [self.length, 0.0, 0.0, 0.0];
        }
        let i = (0..7).rfind(|&i| t >= self.t0[i]).unwrap_or(0);
        let jk = JERK_SIGN[i] * self.jerk;
        let [s, v, a] = advance(self.s0[i], jk, t - self.t0[i]);
        [s, v, a, jk]
    }
}

/// Exact integration of constant jerk `j` over `dt` from $(s, v, a)$.
fn advance([s, v, a]: [f64; 3], j: f64, dt: f64) -> [f64; 3] {
    [
        s + v * dt + a * dt * dt / 2.0 + j * dt * dt * dt / 6.0,
        v + a * dt + j * dt * dt / 2.0,
        a + j * dt,
    ]
}

/// A parametric curve $p(\sigma)$ with its first three derivatives.
#[derive(Clone, Debug, PartialEq)]
enum Curve {
    /// $p = c + r(\cos\varphi, \sin\varphi)$, $\varphi = \varphi_0 + \sigma/r$, $\sigma$ the
    /// arc length and $\varphi_0$ the start angle (`phase`).
    Circle {
        center: [f64; 2],
        radius: f64,
        phase: f64,
    },
    /// Gerono's lemniscate $p = c + (A\sin\sigma, B\sin\sigma\cos\sigma)$, $\sigma \in [0, 2\pi]$.
    FigureEight { center: [f64; 2], ax: f64, az: f64 },
}

impl Curve {
    fn derivatives(&self, sg: f64) -> [[f64; 2]; 4] {
        match *self {
            Curve::Circle {
                center,
                radius: r,
                phase,
            } => {
                // phase 0 adds an exact zero: `circle`'s samples are unchanged
                let (s, c) = (phase + sg / r).sin_cos();
                [
                    [center[0] + r * c, center[1] + r * s],
                    [-s, c],
                    [-c / r, -s / r],
                    [s / (r * r), -c / (r * r)],
                ]
            }
            Curve::FigureEight { center, ax, az } => {
                let (s, c) = sg.sin_cos();
                let (s2, c2) = (2.0 * sg).sin_cos();
                [
                    [center[0] + ax * s, center[1] + 0.5 * az * s2],
                    [ax * c, az * c2],
                    [-ax * s, -2.0 * az * s2],
                    [-ax * c, -4.0 * az * c2],
                ]
            }
        }
    }
}

/// One continuous-time piece of a trajectory.
#[derive(Clone, Debug, PartialEq)]
enum Piece {
    Rest {
        p: [f64; 2],
        duration: f64,
    },
    Line {
        a: [f64; 2],
        e: [f64; 2],
        profile: SCurve,
    },
    Curve {
        curve: Curve,
        profile: SCurve,
    },
}

impl Piece {
    fn duration(&self) -> f64 {
        match self {
            Piece::Rest { duration, .. } => *duration,
            Piece::Line { profile, .. } | Piece::Curve { profile, .. } => profile.duration(),
        }
    }

    fn eval(&self, t: f64) -> [[f64; 2]; 4] {
        match self {
            Piece::Rest { p, .. } => [*p, [0.0; 2], [0.0; 2], [0.0; 2]],
            Piece::Line { a, e, profile } => {
                let s = profile.eval(t);
                let at = |k: usize| [e[0] * s[k], e[1] * s[k]];
                let p = at(0);
                [[a[0] + p[0], a[1] + p[1]], at(1), at(2), at(3)]
            }
            Piece::Curve { curve, profile } => {
                // chain rule: ṗ = p'ṡ, p̈ = p''ṡ² + p's̈, p⃛ = p'''ṡ³ + 3p''ṡs̈ + p's⃛
                let [sg, sd, sdd, sddd] = profile.eval(t);
                let [p, d1, d2, d3] = curve.derivatives(sg);
                let mut out = [p, [0.0; 2], [0.0; 2], [0.0; 2]];
                for i in 0..2 {
                    out[1][i] = d1[i] * sd;
                    out[2][i] = d2[i] * sd * sd + d1[i] * sdd;
                    out[3][i] = d3[i] * sd.powi(3) + 3.0 * d2[i] * sd * sdd + d1[i] * sddd;
                }
                out
            }
        }
    }
}

/// One move of [`Trajectory::from_segments`], from where the previous one stopped, at
/// rest at both ends.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Segment {
    /// A straight jerk-limited rest-to-rest move to `to`.
    Line {
        /// The end point (x, z).
        to: [f64; 2],
    },
    /// `turns` (> 0) times counter-clockwise round the circle about `center` through the
    /// current point, one jerk-limited rest-to-rest profile along the arc length (as
    /// [`Trajectory::circle`]); it ends where it started after whole turns.
    Circle {
        /// The centre (x, z); its distance from the current point is the radius.
        center: [f64; 2],
        /// Number of turns, > 0.
        turns: f64,
    },
}

/// A sampled reference trajectory in the task plane (x, z).
///
/// `position`, `velocity`, `acceleration`, `jerk` are `len() × 2` row-major
/// (columns x, z); `t[k] = k T_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Sample time $T_s$ (s).
    pub ts: f64,
    /// Sample times (length M).
    pub t: Vec<f64>,
    /// $p$ (M × 2).
    pub position: Vec<f64>,
    /// $\dot p$ (M × 2).
    pub velocity: Vec<f64>,
    /// $\ddot p$ (M × 2).
    pub acceleration: Vec<f64>,
    /// $\dddot p$ (M × 2).
    pub jerk: Vec<f64>,
    /// The points the trajectory stops at (polylines and random moves), in order.
    pub waypoints: Vec<[f64; 2]>,
    /// When each waypoint is reached, at rest (s).
    pub waypoint_times: Vec<f64>,
    /// What it is, for the data set's description.
    pub description: String,
    pieces: Vec<(f64, Piece)>,
}

/// A sample of a trajectory (position and derivatives at `t`) checked finite: a radius
/// of 5e-324 m or a v_max of 5e-324 m/s is positive and finite, but its samples are not.
pub(crate) fn check_sample<'a>(t: f64, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidSetting {
            name: "trajectory",
            reason: format!(
                "its sample at t = {t} s is not finite: its sizes or limits are too far from \
                 a robot's (m, m/s, m/s², m/s³) to be sampled"
            ),
        })
    }
}

fn check_point(what: &str, p: [f64; 2]) -> Result<()> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidSetting {
            name: "trajectory point",
            reason: format!("{what} ({}, {}) is not finite", p[0], p[1]),
        })
    }
}

impl Trajectory {
    fn from_pieces(
        pieces: Vec<Piece>, ts: f64, waypoints: Vec<[f64; 2]>, waypoint_times: Vec<f64>,
        description: String,
    ) -> Result<Self> {
        let mut start = 0.0;
        let pieces: Vec<(f64, Piece)> = pieces
            .into_iter()
            .map(|p| {
                let s = start;
                start += p.duration();
                (s, p)
            })
            .collect();
        let total = start;
        let m = super::checked_samples(
            "trajectory",
            (total / ts - 1e-9).ceil().max(0.0) + 1.0,
            total,
            ts,
        )?;
        let mut tr = Self {
            ts,
            t: Vec::with_capacity(m),
            position: Vec::with_capacity(2 * m),
            velocity: Vec::with_capacity(2 * m),
            acceleration: Vec::with_capacity(2 * m),
            jerk: Vec::with_capacity(2 * m),
            waypoints,
            waypoint_times,
            description,
            pieces,
        };
        for k in 0..m {
            let t = k as f64 * ts;
            let [p, v, a, j] = tr.eval(t);
            check_sample(t, p.iter().chain(&v).chain(&a).chain(&j))?;
            tr.t.push(t);
            tr.position.extend_from_slice(&p);
            tr.velocity.extend_from_slice(&v);
            tr.acceleration.extend_from_slice(&a);
            tr.jerk.extend_from_slice(&j);
        }
        Ok(tr)
    }

    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples (never, for a built trajectory).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Duration of the continuous trajectory (s); the last sample is at or after it.
    pub fn duration(&self) -> f64 {
        self.pieces.last().map_or(0.0, |(s, p)| s + p.duration())
    }

    /// $p$ of sample `k`.
    pub fn p(&self, k: usize) -> [f64; 2] {
        [self.position[2 * k], self.position[2 * k + 1]]
    }

    /// The continuous trajectory at time `t`: $(p, \dot p, \ddot p, \dddot p)$; held at
    /// its last point after the end.
    pub fn eval(&self, t: f64) -> [[f64; 2]; 4] {
        let i = self.pieces.iter().rposition(|(s, _)| t >= *s).unwrap_or(0);
        let (s, piece) = &self.pieces[i];
        piece.eval(t - s)
    }

    /// Rest-to-rest jerk-limited moves along straight lines through `waypoints`,
    /// stopping at each, with `settings.rest` at rest before the first and after the
    /// last. Repeated consecutive points are skipped.
    pub fn polyline(waypoints: &[[f64; 2]], settings: &TrajectorySettings) -> Result<Self> {
        settings.validate()?;
        if waypoints.is_empty() {
            return Err(Error::InvalidSetting {
                name: "waypoints",
                reason: "need at least one point".into(),
            });
        }
        for (i, &p) in waypoints.iter().enumerate() {
            check_point(&format!("waypoint {i}"), p)?;
        }
        let mut pieces = vec![Piece::Rest {
            p: waypoints[0],
            duration: settings.rest,
        }];
        let mut times = vec![settings.rest];
        let mut t = settings.rest;
        let mut kept = vec![waypoints[0]];
        for w in waypoints.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l = d[0].hypot(d[1]);
            if l == 0.0 {
                continue;
            }
            let profile = SCurve::new(l, &settings.limits)?;
            t += profile.duration();
            times.push(t);
            kept.push(b);
            pieces.push(Piece::Line {
                a,
                e: [d[0] / l, d[1] / l],
                profile,
            });
        }
        pieces.push(Piece::Rest {
            p: *kept.last().expect("at least one point"),
            duration: settings.rest,
        });
        let description = format!(
            "polyline through {} points, {}",
            kept.len(),
            settings.describe()
        );
        Self::from_pieces(pieces, settings.ts, kept, times, description)
    }

    /// A sequence of rest-to-rest moves from `start`: straight lines and circles
    /// ([`Segment`]), each starting where the previous one stopped, with
    /// `settings.rest` at rest before the first and after the last. The waypoints are
    /// `start` and the end of every segment. Zero-length lines are skipped.
    ///
    /// ```
    /// use flexrobot::sim::{trajectory::Segment, Trajectory};
    /// // a square's side, a full circle about its end, and back
    /// let segments = [
    ///     Segment::Line { to: [1.0, 0.0] },
    ///     Segment::Circle { center: [0.9, 0.0], turns: 1.0 },
    ///     Segment::Line { to: [0.0, 0.0] },
    /// ];
    /// let tr = Trajectory::from_segments([0.0, 0.0], &segments, &Default::default()).unwrap();
    /// assert_eq!(tr.waypoints.len(), 4);
    /// let end = tr.p(tr.len() - 1);
    /// assert!(end[0].abs() < 1e-12 && end[1].abs() < 1e-12);
    /// ```
    ///
    /// Errors: [`Error::InvalidSetting`] for non-finite points, a circle whose centre is
    /// the current point (radius 0) or turns that are not > 0.
    pub fn from_segments(
        start: [f64; 2], segments: &[Segment], settings: &TrajectorySettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_point("start", start)?;
        let mut pieces = vec![Piece::Rest {
            p: start,
            duration: settings.rest,
        }];
        let mut t = settings.rest;
        let (mut times, mut kept) = (vec![t], vec![start]);
        let mut here = start;
        let (mut n_lines, mut n_circles) = (0, 0);
        for (i, seg) in segments.iter().enumerate() {
            let piece = match *seg {
                Segment::Line { to } => {
                    check_point(&format!("segment {i} end"), to)?;
                    let d = [to[0] - here[0], to[1] - here[1]];
                    let l = d[0].hypot(d[1]);
                    if l == 0.0 {
                        continue;
                    }
                    n_lines += 1;
                    Piece::Line {
                        a: here,
                        e: [d[0] / l, d[1] / l],
                        profile: SCurve::new(l, &settings.limits)?,
                    }
                }
                Segment::Circle { center, turns } => {
                    check_point(&format!("segment {i} circle centre"), center)?;
                    let (dx, dz) = (here[0] - center[0], here[1] - center[1]);
                    let radius = dx.hypot(dz);
                    check_positive(&[
                        (
                            "circle radius (distance of the centre from the current point)",
                            radius,
                        ),
                        ("circle turns", turns),
                    ])?;
                    n_circles += 1;
                    Piece::Curve {
                        curve: Curve::Circle {
                            center,
                            radius,
                            phase: dz.atan2(dx),
                        },
                        profile: SCurve::new(
                            2.0 * std::f64::consts::PI * radius * turns,
                            &settings.limits,
                        )?,
                    }
                }
            };
            t += piece.duration();
            // the curve's own end, not the nominal point: whole turns end where they began
            // to rounding, and the rest after must continue exactly from there
            here = piece.eval(piece.duration())[0];
            times.push(t);
            kept.push(here);
            pieces.push(piece);
        }
        pieces.push(Piece::Rest {
            p: here,
            duration: settings.rest,
        });
        let description = format!(
            "{n_lines} lines and {n_circles} circles from ({}, {}), {}",
            start[0],
            start[1],
            settings.describe()
        );
        Self::from_pieces(pieces, settings.ts, kept, times, description)
    }

    /// MODEL.md's closed polygon (the paper's Figure 3.1) as waypoints.
    pub const REFERENCE_WAYPOINTS: [[f64; 2]; 6] = [
        [1.20, 1.05],
        [1.45, 1.05],
        [1.45, 0.80],
        [1.35, 0.65],
        [1.20, 0.65],
        [1.20, 1.05],
    ];

    /// MODEL.md's reference path with its limits, sampled at `ts`.
    pub fn reference_path(ts: f64) -> Result<Self> {
        let settings = TrajectorySettings {
            ts,
            ..TrajectorySettings::default()
        };
        let mut tr = Self::polyline(&Self::REFERENCE_WAYPOINTS, &settings)?;
        tr.description = format!(
            "MODEL.md reference path (closed polygon), {}",
            tr.description
        );
        Ok(tr)
    }

    fn curve(
        curve: Curve, length: f64, limits: JerkLimits, settings: &TrajectorySettings,
        description: String,
    ) -> Result<Self> {
        let profile = SCurve::new(length, &limits)?;
        let start = curve.derivatives(0.0)[0];
        let end = curve.derivatives(length)[0];
        let pieces = vec![
            Piece::Rest {
                p: start,
                duration: settings.rest,
            },
            Piece::Curve {
                curve,
                profile: profile.clone(),
            },
            Piece::Rest {
                p: end,
                duration: settings.rest,
            },
        ];
        let times = vec![settings.rest, settings.rest + profile.duration()];
        Self::from_pieces(pieces, settings.ts, vec![start, end], times, description)
    }

    /// `turns` times around the circle of `radius` about `center`, counter-clockwise in
    /// the (x, z) plane from `center + (radius, 0)`, one jerk-limited rest-to-rest profile
    /// along the arc length. The limits hold for the tangential motion; the centripetal
    /// acceleration $v^2/r$ comes on top.
    pub fn circle(
        center: [f64; 2], radius: f64, turns: f64, settings: &TrajectorySettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_point("circle centre", center)?;
        check_positive(&[("circle radius", radius), ("circle turns", turns)])?;
        let description = format!(
            "circle centre ({}, {}) radius {} m, {} turns, Ts {} s",
            center[0], center[1], radius, turns, settings.ts
        );
        Self::curve(
            Curve::Circle {
                center,
                radius,
                phase: 0.0,
            },
            2.0 * std::f64::consts::PI * radius * turns,
            settings.limits,
            settings,
            description,
        )
    }

    /// Gerono's figure-eight $p = c + (A\sin\theta, B\sin\theta\cos\theta)$, once round,
    /// $\theta$ timed by a jerk-limited rest-to-rest profile from 0 to $2\pi$ whose limits
    /// are the Cartesian ones divided by $\max|p'(\theta)| = \sqrt{A^2 + B^2}$ (so the
    /// speed limit holds; the curvature terms come on top of the acceleration and jerk).
    pub fn figure_eight(
        center: [f64; 2], half_width: f64, height: f64, settings: &TrajectorySettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_point("figure-eight centre", center)?;
        check_positive(&[
            ("figure-eight half width", half_width),
            ("figure-eight height", height),
        ])?;
        let scale = half_width.hypot(height);
        let l = settings.limits;
        let limits = JerkLimits {
            v_max: l.v_max / scale,
            a_max: l.a_max / scale,
            j_max: l.j_max / scale,
        };
        let description = format!(
            "figure-eight centre ({}, {}) half width {} m, lobe height {} m, Ts {} s",
            center[0], center[1], half_width, height, settings.ts
        );
        Self::curve(
            Curve::FigureEight {
                center,
                ax: half_width,
                az: height,
            },
            2.0 * std::f64::consts::PI,
            limits,
            settings,
            description,
        )
    }

    /// `n_moves` rest-to-rest moves between seeded random points drawn uniformly in the
    /// box `lo`–`hi` (x, z) for which `accept` is true; points that are not are drawn
    /// again, up to 10 000 times per point. `accepted` says what `accept` tests, for the
    /// error ("reachable, well-conditioned"). [`super::joint_path::random_moves`] draws
    /// points a robot reaches well.
    pub fn random_moves_where(
        lo: [f64; 2], hi: [f64; 2], n_moves: usize, settings: &TrajectorySettings, seed: u64,
        accepted: &str, mut accept: impl FnMut([f64; 2]) -> bool,
    ) -> Result<Self> {
        settings.validate()?;
        check_point("box corner lo", lo)?;
        check_point("box corner hi", hi)?;
        if !(lo[0] < hi[0] && lo[1] < hi[1]) {
            return Err(Error::InvalidSetting {
                name: "workspace box",
                reason: format!(
                    "lo ({}, {}) must be below hi ({}, {}) in x and z",
                    lo[0], lo[1], hi[0], hi[1]
                ),
            });
        }
        if !((hi[0] - lo[0]).is_finite() && (hi[1] - lo[1]).is_finite()) {
            return Err(Error::InvalidSetting {
                name: "workspace box",
                reason: format!(
                    "({}, {})–({}, {}) is too large to draw points in",
                    lo[0], lo[1], hi[0], hi[1]
                ),
            });
        }
        // each move takes at least one sample
        if n_moves >= super::MAX_SAMPLES {
            return Err(Error::InvalidSetting {
                name: "n_moves",
                reason: format!(
                    "{n_moves} moves: a trajectory may have at most {} samples",
                    super::MAX_SAMPLES
                ),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::with_capacity(n_moves + 1);
        while points.len() < n_moves + 1 {
            let mut found = None;
            for _ in 0..10_000 {
                let p = [
                    rng.random_range(lo[0]..hi[0]),
                    rng.random_range(lo[1]..hi[1]),
                ];
                if accept(p) {
                    found = Some(p);
                    break;
                }
            }
            match found {
                Some(p) => points.push(p),
                None => {
                    return Err(Error::InvalidSetting {
                        name: "workspace box",
                        reason: format!(
                            "no {accepted} point found in ({}, {})–({}, {}) in 10 000 draws",
                            lo[0], lo[1], hi[0], hi[1]
                        ),
                    })
                }
            }
        }
        let mut tr = Self::polyline(&points, settings)?;
        tr.description = format!(
            "{n_moves} random moves in ({}, {})–({}, {}), seed {seed}, {}",
            lo[0], lo[1], hi[0], hi[1], tr.description
        );
        Ok(tr)
    }
}
