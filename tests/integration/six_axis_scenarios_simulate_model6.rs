//! The six-axis scenarios six1–six3 of MODEL6.md simulate the path they should: the
//! noise-free truth follows MODEL6.md's 3-D path within its own deflection (the same
//! bound as the two-axis test: the controller leaves the dynamic deflection to its PD),
//! starts at rest where the IMU reads gravity alone, and the scenarios differ from the
//! nominal robot by exactly MODEL6.md's errors.

use flexrobot::sim::{simulate_reference, Reference, Scenario, Series, SpatialTrajectory};
use flexrobot::Robot;
use nalgebra::Vector3;

/// The first `m` samples of a reference (the first edges of the rectangle, enough to
/// accelerate, cruise and stop along two directions of the tilted plane).
fn truncated(r: &Reference, m: usize) -> Reference {
    let (n, nt) = (r.joint.n_joints, r.p_ref.cols);
    let mut out = r.clone();
    out.t.truncate(m);
    for v in [&mut out.joint.q, &mut out.joint.qd, &mut out.joint.qdd] {
        v.truncate(m * n);
    }
    out.p_ref = Series {
        rows: m,
        cols: nt,
        data: r.p_ref.data[..m * nt].to_vec(),
    };
    out
}

fn reference(m: usize) -> Reference {
    let robot = Robot::six_axis();
    truncated(
        &Reference::spatial(&robot, &SpatialTrajectory::model6_path(5e-4).unwrap()).unwrap(),
        m,
    )
}

#[test]
fn noise_free_six1_follows_the_3d_path_within_its_deflection() {
    let sc = Scenario::six1().noise_free();
    let r = reference(2400);
    let ds = simulate_reference(&sc, &r, 0).unwrap();
    assert_eq!(ds.z.shape(), (2400, 12));
    assert_eq!(ds.p_true.shape(), (2400, 3));
    let robot = &sc.truth;
    let mut d = robot.new_data();
    let (mut e_max, mut defl_max) = (0.0f64, 0.0f64);
    let mut pm = [0.0; 3];
    for k in 0..ds.len() {
        let x = ds.x_true.row(k);
        let e =
            Vector3::from_row_slice(ds.p_true.row(k)) - Vector3::from_row_slice(ds.p_ref.row(k));
        e_max = e_max.max(e.norm());
        robot.tool_position(&mut d, &x[6..12], &mut pm).unwrap();
        let defl = Vector3::from_row_slice(ds.p_true.row(k)) - Vector3::from(pm);
        defl_max = defl_max.max(defl.norm());
    }
    println!(
        "six1 noise-free: tracking error max {:.3} mm, deflection max {:.3} mm",
        1e3 * e_max,
        1e3 * defl_max
    );
    // the tool moves 0.4 m; the controller compensates the static deflection and the
    // feedforward the rigid dynamics, so what remains is the dynamic deflection
    assert!(
        e_max < defl_max.max(1e-3),
        "tracking error {e_max} m against deflection {defl_max} m"
    );
    assert!(
        (5e-4..5e-3).contains(&defl_max),
        "deflection {defl_max} m (MODEL6.md: 0.5–5 mm)"
    );
    // at rest at the start the accelerometer reads gravity alone and the gyro nothing
    let a0 = ds.a_true.row(0);
    let g = Vector3::new(a0[0], a0[1], a0[2]).norm();
    assert!((g - 9.81).abs() < 1e-6, "|a_s| at rest = {g}");
    assert!(
        a0[3..].iter().all(|w| w.abs() < 1e-9),
        "gyro at rest {:?}",
        &a0[3..]
    );
}

#[test]
fn six2_and_six3_carry_the_errors_of_model6() {
    let (six1, six2, six3) = (Scenario::six1(), Scenario::six2(), Scenario::six3());
    assert_eq!(six1.truth, six1.nominal);
    for (t, n) in six2.truth.joints().iter().zip(six2.nominal.joints()) {
        assert!((t.k1 / n.k1 - 1.10).abs() < 1e-12 && (t.k3 / n.k3 - 1.10).abs() < 1e-12);
        assert!((t.damping / n.damping - 0.70).abs() < 1e-12);
        assert!((t.viscous_friction / n.viscous_friction - 1.20).abs() < 1e-12);
        assert!((t.coulomb_friction / n.coulomb_friction - 0.80).abs() < 1e-12);
        assert!((t.motor_inertia / n.motor_inertia - 1.05).abs() < 1e-12);
    }
    // the heavier tool: at the path centre the spindle hangs vertically 1.45 m ahead of
    // axis 2 (x = 1.8 m against 0.35 m), so its 6 kg more weigh 6 · 9.81 · 1.45 ≈ 85 Nm
    // more on axis 2 (the 10 mm shift is vertical: no lever)
    let qa = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];
    let (mut gn, mut gt) = ([0.0; 6], [0.0; 6]);
    let (mut dn, mut dt) = (six2.nominal.arm().new_data(), six2.truth.arm().new_data());
    six2.nominal.arm().gravity_torque(&mut dn, &qa, &mut gn);
    six2.truth.arm().gravity_torque(&mut dt, &qa, &mut gt);
    let extra = (gt[1] - gn[1]).abs();
    let expected = 6.0 * 9.81 * 1.45;
    assert!(
        (extra / expected - 1.0).abs() < 0.02,
        "axis-2 gravity grows by {extra} Nm, not {expected}"
    );
    // six3: the sensors rotated by 0.5° about x and y, so by √2 · 0.5° in all
    let s = six3.truth.sensors();
    let angle = |r: &nalgebra::Matrix3<f64>| ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    let expected = (2.0f64).sqrt() * 0.5f64.to_radians();
    assert!((angle(&s.accelerometer.rotation) - expected).abs() < 1e-5);
    assert!((angle(&s.gyro.as_ref().unwrap().rotation) - expected).abs() < 1e-5);
    assert_eq!(s.accelerometer.offset, Vector3::new(0.010, 0.005, -0.005));
    assert_eq!(
        s.gyro.as_ref().unwrap().bias,
        Vector3::new(2e-3, -1e-3, 1.5e-3)
    );
    assert_eq!(Scenario::by_name("SIX2").unwrap().name, "six2");
}
