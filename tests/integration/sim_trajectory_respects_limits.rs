//! The jerk-limited trajectories: limits respected, corners reached at rest, sampled
//! derivatives consistent with the returned ones.

use flexrobot::sim::{
    check_reachable, random_moves, JerkLimits, SCurve, Trajectory, TrajectorySettings,
};
use flexrobot::{Error, Robot};

const TS: f64 = 5e-4;

fn norm(v: &[f64], k: usize) -> f64 {
    v[2 * k].hypot(v[2 * k + 1])
}

#[test]
fn reference_path_respects_v_a_j_limits() {
    let tr = Trajectory::reference_path(TS).unwrap();
    let l = JerkLimits::MODEL;
    let tol = 1e-9;
    let (mut vmax, mut amax, mut jmax) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..tr.len() {
        vmax = vmax.max(norm(&tr.velocity, k));
        amax = amax.max(norm(&tr.acceleration, k));
        jmax = jmax.max(norm(&tr.jerk, k));
    }
    assert!(vmax <= l.v_max * (1.0 + tol), "peak speed {vmax}");
    assert!(amax <= l.a_max * (1.0 + tol), "peak acceleration {amax}");
    assert!(jmax <= l.j_max * (1.0 + tol), "peak jerk {jmax}");
    // every segment is long enough to reach both v_max and a_max (L ≥ 0.15 m > 0.12 m)
    assert!(
        vmax > 0.999 * l.v_max,
        "peak speed {vmax} should reach v_max"
    );
    assert!(
        amax > 0.999 * l.a_max,
        "peak acceleration {amax} should reach a_max"
    );
}

#[test]
fn reference_path_stops_at_every_corner() {
    let tr = Trajectory::reference_path(TS).unwrap();
    assert_eq!(tr.waypoints.len(), 6);
    assert_eq!(tr.waypoint_times.len(), 6);
    for (i, (&w, &t)) in tr.waypoints.iter().zip(&tr.waypoint_times).enumerate() {
        assert_eq!(w, Trajectory::REFERENCE_WAYPOINTS[i]);
        let [p, v, a, _] = tr.eval(t);
        assert!(
            (p[0] - w[0]).abs() < 1e-12 && (p[1] - w[1]).abs() < 1e-12,
            "corner {i}: at {p:?}, expected {w:?}"
        );
        assert!(v[0].hypot(v[1]) < 1e-12, "corner {i}: velocity {v:?}");
        assert!(a[0].hypot(a[1]) < 1e-9, "corner {i}: acceleration {a:?}");
    }
    // 0.2 s at rest at both ends, starting and ending at the first corner
    let first = Trajectory::REFERENCE_WAYPOINTS[0];
    for k in [
        0,
        (0.19 / TS) as usize,
        tr.len() - 1,
        tr.len() - (0.19 / TS) as usize,
    ] {
        assert_eq!(tr.p(k), first, "sample {k}");
        assert_eq!(norm(&tr.velocity, k), 0.0, "sample {k}");
    }
    assert!((tr.waypoint_times[0] - 0.2).abs() < 1e-15);
    assert!((tr.duration() - tr.waypoint_times[5] - 0.2).abs() < 1e-12);
    // segment times: each of the five segments takes 0.12 s + L / v_max
    let length: f64 = Trajectory::REFERENCE_WAYPOINTS
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let expected = 0.4 + 5.0 * 0.12 + length;
    assert!(
        (tr.duration() - expected).abs() < 1e-12,
        "{} vs {expected}",
        tr.duration()
    );
}

#[test]
fn s_curve_short_segments_drop_phases_and_stay_in_limits() {
    let l = JerkLimits::MODEL;
    // L = 0.12 m: exactly v_max reached; 0.05 m: no cruise; 1e-3 m: no constant acceleration
    for length in [2.0, 0.12, 0.05, 0.016, 1e-3, 1e-7] {
        let s = SCurve::new(length, &l).unwrap();
        let n = 20_000;
        let (mut vp, mut ap, mut jp) = (0.0f64, 0.0f64, 0.0f64);
        let mut prev_s = 0.0;
        for i in 0..=n {
            let [p, v, a, j] = s.eval(s.duration() * i as f64 / n as f64);
            assert!(p >= prev_s - 1e-15, "monotone");
            prev_s = p;
            vp = vp.max(v.abs());
            ap = ap.max(a.abs());
            jp = jp.max(j.abs());
        }
        assert!(vp <= l.v_max + 1e-12 && ap <= l.a_max + 1e-9 && jp <= l.j_max + 1e-9);
        let end = s.eval(s.duration() - 1e-12);
        assert!(
            (end[0] - length).abs() < 1e-9 * length.max(1e-3),
            "L = {length}: ends at {}",
            end[0]
        );
        assert!(end[1].abs() < 1e-6, "L = {length}: ends moving {}", end[1]);
        if length == 0.05 {
            // no cruise: the peak acceleration is a_max but the peak speed below v_max
            assert!((ap - l.a_max).abs() < 1e-9 && vp < l.v_max);
        }
        if length <= 1e-3 {
            assert!(ap < l.a_max);
            // triangular jerk: T = 4 (L / 2j)^(1/3)
            let t = 4.0 * (length / (2.0 * l.j_max)).cbrt();
            assert!((s.duration() - t).abs() < 1e-12);
        }
    }
    assert_eq!(SCurve::new(0.0, &l).unwrap().duration(), 0.0);
}

fn check_derivatives(tr: &Trajectory, what: &str, j_max: f64) {
    // central differences: error ≤ p⃛ Ts²/6 for ṗ; ≤ j Ts/2 for p̈ where the jerk switches
    let ts = tr.ts;
    for k in 1..tr.len() - 1 {
        for c in 0..2 {
            let dp = (tr.position[2 * (k + 1) + c] - tr.position[2 * (k - 1) + c]) / (2.0 * ts);
            let dv = (tr.velocity[2 * (k + 1) + c] - tr.velocity[2 * (k - 1) + c]) / (2.0 * ts);
            let da =
                (tr.acceleration[2 * (k + 1) + c] - tr.acceleration[2 * (k - 1) + c]) / (2.0 * ts);
            let ev = (dp - tr.velocity[2 * k + c]).abs();
            let ea = (dv - tr.acceleration[2 * k + c]).abs();
            assert!(
                ev <= j_max * ts * ts / 6.0 + 1e-9,
                "{what} sample {k} axis {c}: ṗ off by {ev}"
            );
            assert!(
                ea <= j_max * ts / 2.0 + 1e-6,
                "{what} sample {k} axis {c}: p̈ off by {ea}"
            );
            // jerk: only where the jerk is the same at both neighbours (no switch between)
            let (jl, jr) = (tr.jerk[2 * (k - 1) + c], tr.jerk[2 * (k + 1) + c]);
            if (jl - jr).abs() < 1e-9 * j_max && (jl - tr.jerk[2 * k + c]).abs() < 1e-9 * j_max {
                let ej = (da - tr.jerk[2 * k + c]).abs();
                assert!(
                    ej <= 1e-3 * j_max,
                    "{what} sample {k} axis {c}: p⃛ off by {ej}"
                );
            }
        }
    }
}

#[test]
fn sampled_positions_differentiate_to_the_returned_rates() {
    let s = TrajectorySettings::default();
    check_derivatives(
        &Trajectory::reference_path(TS).unwrap(),
        "reference path",
        500.0,
    );
    let circle = Trajectory::circle([1.3, 0.85], 0.15, 1.0, &s).unwrap();
    // circle jerk bound: j + 3 v a / r + v³/r² with v = 1, a = 10, r = 0.15
    check_derivatives(&circle, "circle", 500.0 + 200.0 + 45.0);
    let eight = Trajectory::figure_eight([1.3, 0.85], 0.15, 0.1, &s).unwrap();
    check_derivatives(&eight, "figure-eight", 3000.0);
    let (p0, p1) = (circle.p(0), circle.p(circle.len() - 1));
    assert!((p0[0] - 1.45).abs() < 1e-12 && (p0[1] - 0.85).abs() < 1e-12);
    assert!(
        (p0[0] - p1[0]).abs() < 1e-12 && (p0[1] - p1[1]).abs() < 1e-12,
        "closed circle"
    );
    // the figure-eight's speed respects v_max (its parametric scaling is by max |p'|)
    for k in 0..eight.len() {
        assert!(norm(&eight.velocity, k) <= 1.0 + 1e-9);
    }
}

#[test]
fn random_moves_are_seeded_reachable_and_stop_at_each_point() {
    let robot = Robot::two_axis_nominal();
    let s = TrajectorySettings::default();
    let (lo, hi) = ([1.0, 0.4], [1.6, 1.2]);
    let a = random_moves(&robot, lo, hi, 5, &s, 7).unwrap();
    let b = random_moves(&robot, lo, hi, 5, &s, 7).unwrap();
    let c = random_moves(&robot, lo, hi, 5, &s, 8).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.waypoints, c.waypoints);
    assert_eq!(a.waypoints.len(), 6);
    for (&w, &t) in a.waypoints.iter().zip(&a.waypoint_times) {
        assert!(w[0] >= lo[0] && w[0] < hi[0] && w[1] >= lo[1] && w[1] < hi[1]);
        let [p, v, _, _] = a.eval(t);
        assert!(
            (p[0] - w[0]).abs() < 1e-12 && (p[1] - w[1]).abs() < 1e-12 && v[0].hypot(v[1]) < 1e-12
        );
    }
    check_reachable(&robot, &a).unwrap();
}

#[test]
fn invalid_limits_and_unreachable_points_are_named() {
    let bad = TrajectorySettings {
        limits: JerkLimits {
            v_max: 1.0,
            a_max: -1.0,
            j_max: 500.0,
        },
        ..Default::default()
    };
    let e = Trajectory::polyline(&[[1.2, 1.0], [1.3, 1.0]], &bad).unwrap_err();
    assert!(matches!(e, Error::InvalidParameter { .. }));
    assert!(e.to_string().contains("a_max"), "{e}");
    let e = Trajectory::polyline(&[[1.2, 1.0], [f64::NAN, 1.0]], &Default::default()).unwrap_err();
    assert!(e.to_string().contains("waypoint 1"), "{e}");
    let robot = Robot::two_axis_nominal();
    let far = Trajectory::polyline(&[[1.2, 1.0], [3.0, 1.0]], &Default::default()).unwrap();
    let e = check_reachable(&robot, &far).unwrap_err();
    assert!(
        matches!(&e, Error::Unreachable { point, at: Some(at), .. }
            if point == &[3.0, 1.0] && at == "waypoint 1"),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("waypoint 1")
            && e.to_string().contains("(3, 1)")
            && e.to_string().contains(", 2.5] m"),
        "{e}"
    );
    let e = random_moves(&robot, [5.0, 5.0], [6.0, 6.0], 2, &Default::default(), 1).unwrap_err();
    assert!(e.to_string().contains("no reachable"), "{e}");
}

#[test]
fn a_trajectory_of_too_many_samples_is_refused_before_it_is_allocated() {
    // ts = 1e-9 s made 5e9 samples: the allocation of 5 GB aborted the process
    let fine = TrajectorySettings {
        ts: 1e-9,
        ..Default::default()
    };
    let slow = TrajectorySettings {
        limits: JerkLimits {
            v_max: 1e-12,
            ..JerkLimits::MODEL
        },
        ..Default::default()
    };
    for s in [fine, slow] {
        let e = Trajectory::polyline(&[[1.2, 1.05], [1.3, 1.0]], &s).unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidSetting {
                    name: "trajectory",
                    ..
                }
            ) && e
                .to_string()
                .contains(&format!("{}", flexrobot::sim::MAX_SAMPLES)),
            "{e}"
        );
    }
    let spatial = flexrobot::sim::SpatialTrajectory::polyline(
        &[[1.2, 0.0, 1.0], [1.3, 0.0, 1.0]],
        &flexrobot::sim::SpatialTrajectory::model6_orientation(),
        &fine,
    );
    assert!(matches!(
        spatial,
        Err(Error::InvalidSetting {
            name: "trajectory",
            ..
        })
    ));
    // as many moves as a trajectory has samples at most, and a box to draw from
    let robot = Robot::two_axis_nominal();
    let (lo, hi) = ([1.15, 0.65], [1.5, 1.1]);
    let e = random_moves(&robot, lo, hi, usize::MAX, &Default::default(), 1).unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidSetting {
                name: "n_moves",
                ..
            }
        ),
        "{e}"
    );
    let e = random_moves(
        &robot,
        [-1e308, 0.0],
        [1e308, 1.0],
        2,
        &Default::default(),
        1,
    );
    assert!(
        matches!(
            e,
            Err(Error::InvalidSetting {
                name: "workspace box",
                ..
            })
        ),
        "{e:?}"
    );
}

#[test]
fn sizes_too_small_to_sample_are_errors_not_nans() {
    // a radius and a v_max of 5e-324 are positive and finite, but the circle's
    // acceleration was NaN
    let s = TrajectorySettings {
        limits: JerkLimits {
            v_max: 5e-324,
            a_max: 0.73,
            j_max: 5.5,
        },
        rest: 1.0,
        ts: 5.5,
    };
    match Trajectory::circle([0.0, 0.0], 5e-324, 1.0, &s) {
        Err(
            e @ Error::InvalidSetting {
                name: "trajectory", ..
            },
        ) => assert!(e.to_string().contains("not finite"), "{e}"),
        Err(e) => panic!("expected an invalid trajectory, got {e}"),
        Ok(tr) => panic!("a circle of {} samples", tr.len()),
    }
}

mod multisine {
    use flexrobot::sim::{multisine, simulate_reference, JointLimits, MultisineSettings, Scenario};
    use flexrobot::Robot;
    use std::f64::consts::PI;

    fn settings(n: usize) -> MultisineSettings {
        MultisineSettings {
            center: if n == 2 {
                vec![0.6, -1.2]
            } else {
                vec![0.0, -1.34, 1.46, 0.0, 1.45, 0.0]
            },
            amplitude: vec![0.15; n],
            base_frequency: 0.5,
            harmonics_per_joint: 3,
            periods: 2,
            ramp: 0.5,
            ts: super::TS,
            seed: 4,
        }
    }

    #[test]
    fn multisine_starts_and_ends_at_rest_and_its_rates_differentiate_its_angles() {
        for robot in [Robot::two_axis_nominal(), Robot::six_axis()] {
            let n = robot.n_joints();
            let s = settings(n);
            let e = multisine(&robot, &s, &JointLimits::default()).unwrap();
            let j = &e.reference.joint;
            let m = e.reference.t.len();
            assert_eq!(e.scale, 1.0, "no limits, no scaling");
            for i in 0..n {
                for k in [0, m - 1] {
                    assert!(
                        (j.q[k * n + i] - s.center[i]).abs() < 1e-12,
                        "joint {i} at {k}"
                    );
                    assert!(j.qd[k * n + i].abs() < 1e-9 && j.qdd[k * n + i].abs() < 1e-6);
                }
                // the amplitude is the largest excursion
                let dev = (0..m)
                    .map(|k| (j.q[k * n + i] - s.center[i]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    (dev - 0.15).abs() < 1e-3,
                    "joint {i}: largest excursion {dev}"
                );
                // fourth-order central differences of the sampled q and q̇, against the
                // joint's largest rate and acceleration (their own error is ~1e-6 of it)
                let col = |v: &[f64]| -> Vec<f64> { (0..m).map(|k| v[k * n + i]).collect() };
                let (q, qd, qdd) = (col(&j.q), col(&j.qd), col(&j.qdd));
                let d4 = |y: &[f64], k: usize| {
                    (-y[k + 2] + 8.0 * y[k + 1] - 8.0 * y[k - 1] + y[k - 2]) / (12.0 * s.ts)
                };
                let amax = |y: &[f64]| y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let (vmax, amx) = (amax(&qd), amax(&qdd));
                // (the window's third derivative jumps where the ramps end, which a
                // difference across it sees)
                let t = &e.reference.t;
                let total = t[m - 1];
                let kink = |k: usize| {
                    [s.ramp, total - s.ramp]
                        .iter()
                        .any(|&b| (t[k] - b).abs() < 2.5 * s.ts)
                };
                for k in (2..m - 2).filter(|&k| !kink(k)) {
                    let (ev, ea) = ((d4(&q, k) - qd[k]).abs(), (d4(&qd, k) - qdd[k]).abs());
                    assert!(
                        ev < 1e-4 * vmax,
                        "q̇ of joint {i} at {k}: {} vs {}",
                        d4(&q, k),
                        qd[k]
                    );
                    assert!(
                        ea < 1e-4 * amx,
                        "q̈ of joint {i} at {k}: {} vs {}",
                        d4(&qd, k),
                        qdd[k]
                    );
                }
            }
        }
    }

    #[test]
    fn each_joint_moves_at_its_own_frequencies() {
        // over the full-excitation periods the projection of joint i's motion on a
        // harmonic of another joint vanishes, on its own is large
        let robot = Robot::two_axis_nominal();
        let s = settings(2);
        let e = multisine(&robot, &s, &JointLimits::default()).unwrap();
        let (t, j) = (&e.reference.t, &e.reference.joint);
        let inside: Vec<usize> = (0..t.len())
            .filter(|&k| t[k] >= s.ramp && t[k] < s.ramp + s.periods as f64 / s.base_frequency)
            .collect();
        let power = |i: usize, harmonic: f64| -> f64 {
            let w = 2.0 * PI * harmonic * s.base_frequency;
            let (mut a, mut b) = (0.0, 0.0);
            for &k in &inside {
                let y = j.q[k * 2 + i] - s.center[i];
                a += y * (w * t[k]).sin();
                b += y * (w * t[k]).cos();
            }
            (a * a + b * b).sqrt() * 2.0 / inside.len() as f64
        };
        for i in 0..2 {
            for h in 1..=6 {
                let p = power(i, h as f64);
                if (h - 1) % 2 == i {
                    assert!(p > 0.02, "joint {i}, its harmonic {h}: {p}");
                } else {
                    assert!(p < 1e-3, "joint {i}, joint {}'s harmonic {h}: {p}", 1 - i);
                }
            }
        }
    }

    #[test]
    fn a_torque_limit_scales_the_excitation_and_the_simulated_robot_keeps_to_it() {
        let robot = Robot::two_axis_nominal();
        let s = MultisineSettings {
            amplitude: vec![0.3, 0.3],
            base_frequency: 1.0,
            ..settings(2)
        };
        let free = multisine(&robot, &s, &JointLimits::default()).unwrap();
        let limit: Vec<f64> = free.peak_torque.iter().map(|u| 0.8 * u).collect();
        let limits = JointLimits {
            torque: Some(limit.clone()),
            ..Default::default()
        };
        let e = multisine(&robot, &s, &limits).unwrap();
        assert!(e.scale < 1.0, "scaled by {}", e.scale);
        let worst = e
            .peak_torque
            .iter()
            .zip(&limit)
            .map(|(u, l)| u / l)
            .fold(0.0, f64::max);
        assert!(worst <= 1.0 && worst > 0.99, "the limit binds: {worst}");
        // the closed loop (feedforward from the model, PD on the motor angles) applies
        // what the reference needs: within a few percent of the limit
        let data = simulate_reference(&Scenario::sim1().noise_free(), &e.reference, 1).unwrap();
        for i in 0..2 {
            let peak = (0..data.len())
                .map(|k| data.u.at(k, i).abs())
                .fold(0.0, f64::max);
            assert!(
                peak < 1.05 * limit[i],
                "joint {i}: applied {peak:.1} Nm, limit {:.1} Nm",
                limit[i]
            );
        }
    }

    #[test]
    fn limits_that_cannot_be_met_are_named() {
        let robot = Robot::two_axis_nominal();
        let s = settings(2);
        let tight = JointLimits {
            position: Some(vec![(0.0, 1.0), (-1.3, 0.0)]),
            ..Default::default()
        };
        let e = multisine(&robot, &s, &tight).unwrap_err().to_string();
        assert!(e.contains("joint 2") && e.contains("limits"), "{e}");
        let weak = JointLimits {
            torque: Some(vec![1.0, 1e6]),
            ..Default::default()
        };
        let e = multisine(&robot, &s, &weak).unwrap_err().to_string();
        assert!(
            e.contains("joint 1") && e.contains("hold the centre"),
            "{e}"
        );
        let bad = MultisineSettings {
            amplitude: vec![0.1],
            ..settings(2)
        };
        assert!(multisine(&robot, &bad, &JointLimits::default()).is_err());
        let refused = |s: MultisineSettings| {
            multisine(&robot, &s, &JointLimits::default())
                .unwrap_err()
                .to_string()
        };
        let e = refused(MultisineSettings {
            base_frequency: 300.0,
            ..settings(2)
        });
        assert!(e.contains("sample rate"), "{e}");
        let e = refused(MultisineSettings {
            harmonics_per_joint: 0,
            ..settings(2)
        });
        assert!(
            e.ends_with("harmonics_per_joint (0) and periods (2) must be >= 1"),
            "{e}"
        );
    }
}
