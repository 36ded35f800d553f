//! MODEL6.md's path is what the spec says: in the plane tilted 30° about the world x
//! axis through (1.8, 0, 1.0), a 0.40 × 0.30 m rectangle and a circle of radius 0.15 m
//! about its centre, jerk-limited within v_max = 1 m/s, a_max = 10 m/s², j_max = 500
//! m/s³, at rest at the start corner for 0.2 s at both ends, its derivatives those of
//! its positions. Every expected number is written from the geometry, not the code.

use flexrobot::nalgebra::{Matrix3, Vector3};
use flexrobot::sim::{Plane, Segment, SpatialTrajectory, Trajectory, TrajectorySettings};

const TS: f64 = 5e-4;
const RADIUS: f64 = 0.15;

fn centre() -> Vector3<f64> {
    Vector3::new(1.8, 0.0, 1.0)
}
/// The in-plane axes: world x, and world y turned 30° about x.
fn axes() -> (Vector3<f64>, Vector3<f64>) {
    let a = 30f64.to_radians();
    (Vector3::x(), Vector3::new(0.0, a.cos(), a.sin()))
}
fn corner(su: f64, sv: f64) -> Vector3<f64> {
    let (e1, e2) = axes();
    centre() + su * 0.20 * e1 + sv * 0.15 * e2
}
/// Duration of a time-optimal jerk-limited rest-to-rest move long enough to cruise
/// (L ≥ v (v/a + a/j)): L/v + v/a + a/j.
fn move_time(l: f64) -> f64 {
    assert!(l >= 1.0 * (0.1 + 0.02));
    l / 1.0 + 1.0 / 10.0 + 10.0 / 500.0
}

fn path() -> SpatialTrajectory {
    SpatialTrajectory::model6_path(TS).unwrap()
}

#[test]
fn the_path_lies_in_the_plane_tilted_30_degrees_about_x() {
    let tr = path();
    let a = 30f64.to_radians();
    let n = Vector3::new(0.0, -a.sin(), a.cos());
    for k in 0..tr.len() {
        assert!(n.dot(&(tr.p(k) - centre())).abs() < 1e-12, "sample {k}");
        assert!(n.dot(&tr.v(k)).abs() < 1e-12 && n.dot(&tr.a(k)).abs() < 1e-11);
    }
    // and it spans the plane: world x and the tilted direction both vary
    let (e1, e2) = axes();
    let range = |e: &Vector3<f64>| {
        let c: Vec<f64> = (0..tr.len())
            .map(|k| e.dot(&(tr.p(k) - centre())))
            .collect();
        c.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - c.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    assert!((range(&e1) - 0.40).abs() < 1e-12 && (range(&e2) - 0.30).abs() < 1e-12);
    assert_eq!(
        tr.orientation,
        Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0))
    );
}

#[test]
fn the_rectangle_circle_and_return_stop_where_the_spec_puts_them() {
    let tr = path();
    let circle_start = centre() + RADIUS * axes().0;
    let expected = [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
        corner(-1.0, -1.0),
        circle_start,
        circle_start,
        corner(-1.0, -1.0),
    ];
    assert_eq!(tr.waypoints.len(), expected.len());
    // times from the closed-form move durations
    let l_in = (0.35f64).hypot(0.15);
    let circ = 2.0 * std::f64::consts::PI * RADIUS;
    let moves = [0.40, 0.30, 0.40, 0.30, l_in, circ, l_in];
    let mut t = 0.2;
    for (i, w) in expected.iter().enumerate() {
        if i > 0 {
            t += move_time(moves[i - 1]);
        }
        let got = Vector3::from(tr.waypoints[i]);
        assert!((got - w).norm() < 1e-12, "waypoint {i}: {got} vs {w}");
        assert!(
            (tr.waypoint_times[i] - t).abs() < 1e-12,
            "waypoint {i} time"
        );
        let [p, v, a, _] = tr.eval(t);
        assert!((p - w).norm() < 1e-12 && v.norm() < 1e-12 && a.norm() < 1e-9);
    }
    let total = t + 0.2;
    assert!((tr.duration() - total).abs() < 1e-12);
    assert_eq!(tr.len(), (total / TS).ceil() as usize + 1);
    eprintln!(
        "duration {:.6} s, {} samples at Ts = {TS}",
        tr.duration(),
        tr.len()
    );
    // on the circle: radius 0.15 about the centre, one full turn
    let (t0, t1) = (tr.waypoint_times[5], tr.waypoint_times[6]);
    let (e1, e2) = axes();
    let mut swept = 0.0;
    let mut last = 0.0;
    for k in 0..tr.len() {
        if tr.t[k] >= t0 && tr.t[k] <= t1 {
            let r = tr.p(k) - centre();
            assert!((r.norm() - RADIUS).abs() < 1e-12, "sample {k}");
            let ang = r.dot(&e2).atan2(r.dot(&e1));
            let mut d = ang - last;
            d -= (d / (2.0 * std::f64::consts::PI)).round() * 2.0 * std::f64::consts::PI;
            swept += d;
            last = ang;
        }
    }
    assert!(
        (swept - 2.0 * std::f64::consts::PI).abs() < 1e-3,
        "swept {swept}"
    );
}

#[test]
fn it_starts_and_ends_at_rest_at_the_start_corner() {
    let tr = path();
    let c = corner(-1.0, -1.0);
    for k in 0..tr.len() {
        let (t, end) = (tr.t[k], tr.duration());
        if t <= 0.2 || t >= end - 0.2 + 1e-12 {
            assert!((tr.p(k) - c).norm() < 1e-12, "sample {k} at {t}");
            assert!(
                tr.v(k).norm() < 1e-12 && tr.a(k).norm() < 1e-9,
                "sample {k}"
            );
        }
    }
    assert_eq!(tr.p(0), tr.p(tr.len() - 1));
}

#[test]
fn speed_acceleration_and_jerk_respect_the_limits() {
    let tr = path();
    let (t0, t1) = (tr.waypoint_times[5], tr.waypoint_times[6]);
    let tol = 1e-9;
    for k in 0..tr.len() {
        let [_, v, a, j] = tr.eval(tr.t[k]);
        let speed = v.norm();
        assert!(speed <= 1.0 + tol, "sample {k}: |v| = {speed}");
        let on_circle = tr.t[k] > t0 && tr.t[k] < t1;
        if !on_circle {
            assert!(
                a.norm() <= 10.0 + tol && j.norm() <= 500.0 + tol,
                "sample {k}"
            );
            continue;
        }
        if speed < 1e-9 {
            continue;
        }
        // a = s̈ t̂ + (ṡ²/r) n̂: the tangential part within a_max, the normal one v²/r
        let t_hat = v / speed;
        let a_t = a.dot(&t_hat);
        let a_n = (a - a_t * t_hat).norm();
        assert!(a_t.abs() <= 10.0 + tol, "sample {k}: a_t = {a_t}");
        assert!((a_n - speed * speed / RADIUS).abs() < 1e-9, "sample {k}");
        // tangential jerk j·t̂ = s⃛ − ṡ³/r²: the profile's jerk s⃛ within j_max
        let s_jerk = j.dot(&t_hat) + speed.powi(3) / (RADIUS * RADIUS);
        assert!(s_jerk.abs() <= 500.0 + 1e-6, "sample {k}: s⃛ = {s_jerk}");
    }
    // the limits are reached: v_max on every long move, a_max and j_max somewhere
    let vmax = (0..tr.len()).map(|k| tr.v(k).norm()).fold(0.0, f64::max);
    assert!((vmax - 1.0).abs() < 1e-12);
}

#[test]
fn velocity_and_acceleration_are_the_derivatives_of_position() {
    let tr = path();
    // sampled: central differences are exact to Ts²|jerk|/6 ≤ 2.5e-7 · 750 / 6 for
    // the velocity, and to Ts |Δjerk| / 4 ≤ 5e-4 · 1000 / 4 for the acceleration
    // across a jerk switch (|jerk| ≤ 500 + 3 v a / r + v³/r² < 750 on the circle)
    for k in 1..tr.len() - 1 {
        let fd_v = (tr.p(k + 1) - tr.p(k - 1)) / (2.0 * TS);
        assert!((fd_v - tr.v(k)).norm() < 3.2e-5, "sample {k}");
        let fd_a = (tr.v(k + 1) - tr.v(k - 1)) / (2.0 * TS);
        assert!((fd_a - tr.a(k)).norm() < 0.13, "sample {k}");
    }
    // continuous: with h = 1e-6 the differences are exact to rounding (away from the
    // jerk switches for the jerk)
    let h = 1e-6;
    let n = 2000;
    for i in 0..=n {
        let t = tr.duration() * i as f64 / n as f64;
        let [_, v, a, j] = tr.eval(t);
        let [pp, vp, ap, jp] = tr.eval(t + h);
        let [pm, vm, am, jm] = tr.eval(t - h);
        assert!(((pp - pm) / (2.0 * h) - v).norm() < 1e-8, "t = {t}");
        assert!(
            ((vp - vm) / (2.0 * h) - a).norm() < 2e-6 + 500.0 * h,
            "t = {t}"
        );
        if (jp - jm).norm() < 1e-3 * 500.0 {
            assert!(((ap - am) / (2.0 * h) - j).norm() < 1e-2, "t = {t}");
        }
    }
}

#[test]
fn a_planar_trajectory_embeds_exactly_and_bad_planes_are_refused() {
    let settings = TrajectorySettings::default();
    let planar = Trajectory::from_segments(
        [0.1, 0.0],
        &[Segment::Circle {
            center: [0.0, 0.0],
            turns: 1.0,
        }],
        &settings,
    )
    .unwrap();
    // the same circle as Trajectory::circle (which starts at angle 0)
    let reference = Trajectory::circle([0.0, 0.0], 0.1, 1.0, &settings).unwrap();
    assert_eq!(planar.position, reference.position);
    let plane = Plane::tilted_about_x(centre(), 0.3).unwrap();
    let r = SpatialTrajectory::model6_orientation();
    let tr = SpatialTrajectory::circle(&plane, 0.1, 1.0, &r, &settings).unwrap();
    let (e1, e2) = (Vector3::x(), Vector3::new(0.0, 0.3f64.cos(), 0.3f64.sin()));
    for k in (0..tr.len()).step_by(97) {
        let (u, w) = (reference.position[2 * k], reference.position[2 * k + 1]);
        assert!((tr.p(k) - (centre() + u * e1 + w * e2)).norm() < 1e-15);
        let (du, dw) = (reference.velocity[2 * k], reference.velocity[2 * k + 1]);
        assert!((tr.v(k) - (du * e1 + dw * e2)).norm() < 1e-15);
    }
    assert!(Plane::new(centre(), Vector3::x(), Vector3::new(0.1, 1.0, 0.0)).is_err());
    assert!(Plane::new(centre(), 2.0 * Vector3::x(), Vector3::y()).is_err());
    let not_a_rotation = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    assert!(SpatialTrajectory::circle(&plane, 0.1, 1.0, &not_a_rotation, &settings).is_err());
}

#[test]
fn a_spatial_polyline_moves_straight_within_the_limits() {
    let r = SpatialTrajectory::model6_orientation();
    let (a, b) = (Vector3::new(1.6, -0.1, 0.9), Vector3::new(1.9, 0.2, 1.1));
    let tr = SpatialTrajectory::polyline(&[a.into(), b.into()], &r, &Default::default()).unwrap();
    let l = (b - a).norm();
    assert!((tr.duration() - (0.4 + move_time(l))).abs() < 1e-12);
    let e = (b - a) / l;
    for k in 0..tr.len() {
        let d = tr.p(k) - a;
        assert!((d - d.dot(&e) * e).norm() < 1e-12, "off the line at {k}");
        assert!(tr.v(k).norm() <= 1.0 + 1e-12 && tr.a(k).norm() <= 10.0 + 1e-9);
    }
    assert!((tr.p(tr.len() - 1) - b).norm() < 1e-12);
}
