//! The simulator's motor PD is checked in discrete time (see `flexrobot::sim::controller`):
//! the gains of sim1–sim3 pass, and on a six-axis arm of KR 210 size
//! (`tests/data/kr210_like.*`) the gains the check refuses do blow up in simulation,
//! at the growth rate it predicts, while those it accepts stay bounded.
//!
//! Measured at Ts = 0.5 ms (default 10 Hz design, ζ = 0.7, 100 Hz velocity low-pass):
//! the six-axis arm held at KUKA's home pose is stable up to 3.22 Hz (axis 2 leads: it
//! carries 1.4e3 kg m², its motor 10 kg m²), where the motor-alone Jury bound says
//! 3.19 Hz; at 5 Hz the loop is predicted to grow by 1.0765 per sample and the
//! simulation grows by 1.0773; the two-axis robot is stable up to 89 Hz.

use crate::common::joints_edited;
use flexrobot::sim::{
    simulate, Controller, ControllerSettings, JointTrajectory, NoiseLevels, Scenario, Trajectory,
};
use flexrobot::{DiscreteRobot, Discretization, Error, Robot, Scheme};
use nalgebra::DMatrix;
use std::f64::consts::{FRAC_PI_2, PI};

const TS: f64 = 5e-4;

/// KUKA's home pose: upper arm up (A2 = −90°), forearm forward (A3 = +90°).
const HOME: [f64; 6] = [0.0, -FRAC_PI_2, FRAC_PI_2, 0.0, 0.0, 0.0];

fn kr210_like() -> Robot {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    flexrobot::urdf::robot_from_urdf_files(
        format!("{dir}kr210_like.urdf"),
        format!("{dir}kr210_like.flex.toml"),
    )
    .unwrap()
}

/// The robot without Coulomb friction, whose linearisation is exactly the check's (the
/// check leaves the Coulomb slope out; at rest it would damp small motions).
fn without_coulomb(r: &Robot) -> Robot {
    joints_edited(r, |j| j.coulomb_friction = 0.0)
}

/// Hold the pose `q` for `m` samples.
fn hold(q: &[f64], m: usize) -> JointTrajectory {
    let n = q.len();
    JointTrajectory {
        n_joints: n,
        q: q.repeat(m),
        qd: vec![0.0; n * m],
        qdd: vec![0.0; n * m],
    }
}

fn settings(hz: f64, check: bool) -> ControllerSettings {
    ControllerSettings {
        bandwidth_hz: hz,
        check_stability: check,
        ..Default::default()
    }
}

/// The largest deviation of u from the holding torque per sample, over `m` samples of
/// the closed loop run as `simulate` runs it (controller, then RK4 with 10 sub-steps),
/// noise-free, from the static equilibrium at `q` with joint 2's motor moving at `kick`
/// (rad/s). Below about 1e-9 rad/s the rounding of $q_m$ (a few 1e-16 rad) keeps a
/// 1e-6 Nm chatter going; above 1e-1 rad/s the loop is no longer linear.
fn deviation_per_sample(
    robot: &Robot, q: &[f64], ctrl: &mut Controller, kick: f64, m: usize,
) -> Vec<f64> {
    let n = robot.n_joints();
    let model = DiscreteRobot::new(
        robot.clone(),
        Discretization::new(Scheme::Rk4, TS, 10).unwrap(),
    )
    .unwrap();
    let mut dd = model.new_data();
    let mut d = robot.new_data();
    let (mut x, mut x_next, mut u) = (vec![0.0; 4 * n], vec![0.0; 4 * n], vec![0.0; n]);
    robot.static_equilibrium(&mut d, q, &mut x, &mut u).unwrap();
    let u_hold = u.clone();
    x[3 * n + 1] += kick;
    let mut out = Vec::with_capacity(m);
    for k in 0..m {
        let qm = x[n..2 * n].to_vec();
        ctrl.update(k, &qm, &mut u).unwrap();
        out.push(
            u.iter()
                .zip(&u_hold)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
        model.step(&mut dd, &x, &u, None, &mut x_next).unwrap();
        std::mem::swap(&mut x, &mut x_next);
    }
    out
}

/// Growth factor per sample of the envelope of `dev` (its maximum over windows of `w`
/// samples, longer than the period of the mode that dominates) from sample `a` to `b`.
fn growth(dev: &[f64], a: usize, b: usize, w: usize) -> f64 {
    let env = |k: usize| dev[k..k + w].iter().copied().fold(0.0, f64::max);
    (env(b) / env(a)).powf(1.0 / (b - a) as f64)
}

fn refusal(robot: &Robot, q: &[f64], hz: f64) -> (usize, f64, f64) {
    match Controller::new(robot, &hold(q, 10), TS, &settings(hz, true)) {
        Err(Error::UnstableController {
            joint,
            limit_hz,
            spectral_radius,
            bandwidth_hz,
            ts,
        }) => {
            assert_eq!((bandwidth_hz, ts), (hz, TS));
            (joint, limit_hz, spectral_radius)
        }
        Err(e) => panic!("{hz} Hz: expected UnstableController, got {e}"),
        Ok(c) => panic!("{hz} Hz accepted, ρ = {}", c.spectral_radius()),
    }
}

#[test]
fn the_gains_of_sim1_to_sim3_pass_the_check() {
    for sc in [Scenario::sim1(), Scenario::sim2(), Scenario::sim3()] {
        assert_eq!(sc.controller, ControllerSettings::default());
        let tr = Trajectory::reference_path(sc.ts).unwrap();
        let jt = JointTrajectory::new(&sc.nominal, &tr).unwrap();
        let c = Controller::new(&sc.nominal, &jt, sc.ts, &sc.controller).unwrap();
        assert!(
            c.spectral_radius() < 1.0,
            "{}: ρ = {}",
            sc.name,
            c.spectral_radius()
        );
        simulate(&sc, &tr, 0).unwrap();
    }
    // and with room to spare: the two-axis robot is refused only near 90 Hz
    let robot = Robot::two_axis_nominal();
    let q = flexrobot::study::reference_pose();
    assert!(Controller::new(&robot, &hold(&q, 10), TS, &settings(50.0, true)).is_ok());
    let (_, limit, _) = refusal(&robot, &q, 100.0);
    assert!((50.0..100.0).contains(&limit), "{limit} Hz");
}

#[test]
fn the_kr210_like_arm_is_refused_at_10_and_5_hz_and_accepted_at_2() {
    let robot = kr210_like();
    for hz in [10.0, 5.0] {
        let (joint, limit, rho) = refusal(&robot, &HOME, hz);
        assert_eq!(joint, 2, "axis 2 carries the most inertia at home");
        assert!(
            (2.0..5.0).contains(&limit) && rho > 1.0,
            "{limit} Hz, ρ {rho}"
        );
    }
    let c = Controller::new(&robot, &hold(&HOME, 10), TS, &settings(2.0, true)).unwrap();
    assert!(c.spectral_radius() < 1.0);
    // simulate refuses before it integrates anything
    let mut sc = Scenario::new("kr210", "", robot.clone(), robot, NoiseLevels::MODEL).unwrap();
    sc.controller.bandwidth_hz = 5.0;
    let tr = Trajectory::polyline(&[[1.765, 1.784]], &Default::default()).unwrap();
    assert!(matches!(
        simulate(&sc, &tr, 0),
        Err(Error::UnstableController { .. })
    ));
}

/// The limit is where the motor alone, $J_m r^2$, loses stability under the PD sized for
/// $J_i = J_m r^2 + M_{a,ii}$: Jury's conditions $b < 2$, $a < 2b(2-b)/(2+b)$ with
/// $a = J_i(\omega T_s)^2/(J_m r^2)$, $b = 2\zeta J_i\omega T_s/(J_m r^2)$ (the module docs'
/// derivation, solved here by bisection). The gear spring, the damping and the low-pass
/// that the full loop has on top move the limit by a few per cent.
#[test]
fn the_limit_is_the_motor_alone_jury_bound() {
    let robot = kr210_like();
    let (joint, limit_hz, _) = refusal(&robot, &HOME, 10.0);
    let i = joint - 1;
    let mut ad = robot.arm().new_data();
    let mut ma = DMatrix::zeros(6, 6);
    robot.arm().mass_matrix(&mut ad, &HOME, &mut ma);
    let jm = robot.joints()[i].arm_side_motor_inertia();
    let ratio = (jm + ma[(i, i)]) / jm;
    assert!(ratio > 100.0, "inertia ratio {ratio}");
    let zeta = ControllerSettings::default().damping_ratio;
    let stable = |w: f64| {
        let (a, b) = (ratio * (w * TS).powi(2), 2.0 * zeta * ratio * w * TS);
        b < 2.0 && a < 2.0 * b * (2.0 - b) / (2.0 + b)
    };
    let (mut lo, mut hi) = (0.0, 2.0 / (zeta * ratio * TS));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let jury_hz = lo / (2.0 * PI);
    println!("limit: full loop {limit_hz} Hz, motor alone (Jury) {jury_hz} Hz, J_i/J_m r² {ratio}");
    assert!(
        (limit_hz / jury_hz - 1.0).abs() < 0.05,
        "full loop {limit_hz} Hz, motor alone {jury_hz} Hz"
    );
}

#[test]
fn refused_gains_grow_at_the_predicted_rate_and_accepted_ones_decay() {
    let robot = without_coulomb(&kr210_like());
    let (_, limit, rho_5hz) = refusal(&robot, &HOME, 5.0);
    let run = |hz: f64, kick: f64, a: usize, b: usize, w: usize| {
        let mut c = Controller::new(&robot, &hold(&HOME, 10), TS, &settings(hz, false)).unwrap();
        let dev = deviation_per_sample(&robot, &HOME, &mut c, kick, b + w);
        let (rho, g) = (c.spectral_radius(), growth(&dev, a, b, w));
        println!("{hz} Hz: ρ predicted {rho}, simulated growth {g} per sample");
        (rho, g)
    };
    // at 5 Hz: a mode grows by ρ per sample (near 250 Hz: windows of 50 samples hold a
    // period), and the simulation grows by as much once the slower-growing one has
    // fallen behind
    let (rho, g) = run(5.0, 1e-10, 150, 280, 50);
    assert_eq!(rho, rho_5hz);
    assert!(rho > 1.05);
    assert!(
        (g - rho).abs() < 0.02 * (rho - 1.0),
        "simulated {g}, predicted {rho}"
    );
    // just above the limit the loop grows as predicted
    let (rho, g) = run(1.03 * limit, 1e-10, 1000, 2900, 50);
    assert!(
        rho > 1.0 && (g - rho).abs() < 0.02 * (rho - 1.0),
        "ρ {rho}, simulated {g}"
    );
    // just below it the loop decays, and no slower than the slowest mode predicted (a
    // 1.7 Hz mode of the arm, hence windows of 1200 samples; the kick excites faster
    // ones more, so the envelope falls faster at first)
    let (rho, g) = run(0.97 * limit, 1e-4, 0, 3000, 1200);
    assert!(
        rho < 1.0 && g < 1.0 && g <= rho + 1e-5,
        "ρ {rho}, simulated {g}"
    );
}

#[test]
fn with_friction_the_unchecked_loop_blows_up_along_a_path_and_the_accepted_one_does_not() {
    let robot = kr210_like();
    let tr = Trajectory::polyline(&[[1.765, 1.784], [1.965, 1.684]], &Default::default()).unwrap();
    let jt = JointTrajectory::new(&robot, &tr).unwrap();
    let q0 = &jt.q[..6];
    let limit = match Controller::new(&robot, &hold(q0, 10), TS, &settings(10.0, true)) {
        Err(Error::UnstableController { limit_hz, .. }) => limit_hz,
        other => panic!("{other:?}"),
    };
    println!("limit at the path's first pose: {limit} Hz");
    let run = |hz: f64, check: bool| {
        let mut sc = Scenario::new(
            "kr210",
            "",
            robot.clone(),
            robot.clone(),
            NoiseLevels::MODEL,
        )
        .unwrap();
        sc.controller = settings(hz, check);
        simulate(&sc, &tr, 3)
    };
    for hz in [10.0, 5.0] {
        assert!(matches!(
            run(hz, true),
            Err(Error::UnstableController { .. })
        ));
        match run(hz, false) {
            Err(Error::NonFinite { .. }) => {}
            Ok(d) => {
                let u = d.u.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(u > 1e6, "{hz} Hz: |u| at most {u} Nm");
            }
            Err(e) => panic!("{e}"),
        }
    }
    // accepted gains track: |u| stays of the size of the holding torque (≈ 5e3 Nm)
    let d = run(0.8 * limit, true).unwrap();
    let u = d.u.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(u < 1e5, "{} Hz: |u| up to {u} Nm", 0.8 * limit);
}
